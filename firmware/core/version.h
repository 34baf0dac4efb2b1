/* Firmware version: the frame header's version word (docs/wire-format.md) and the `version` reply. */
#ifndef FG_VERSION_H
#define FG_VERSION_H

#define FG_VERSION_MAJOR 0
#define FG_VERSION_MINOR 1
#define FG_VERSION_PATCH 0
#define FG_VERSION_BUILD 0
/** major << 24 | minor << 16 | patch << 8 | build (fusegrasp.wire.FIRMWARE_VERSION) */
#define FG_FIRMWARE_VERSION                                                                     \
    (((uint32_t)FG_VERSION_MAJOR << 24) | ((uint32_t)FG_VERSION_MINOR << 16) | ((uint32_t)FG_VERSION_PATCH << 8) \
     | (uint32_t)FG_VERSION_BUILD)

#endif /* FG_VERSION_H */
