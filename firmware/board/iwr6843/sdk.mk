# The IWR6843 MSS firmware against TI's mmWave SDK 3.x: `make -C firmware iwr6843` with
# MMWAVE_SDK_INSTALL_PATH set (and the SDK's setenv: R4F_CODEGEN_INSTALL_PATH, XDC_INSTALL_PATH,
# BIOS_INSTALL_PATH). NEVER RUN: written against the SDK's documented build layout and driver API, not
# yet built with a real SDK (firmware/README.md). Output: build/iwr6843-sdk/fg_iwr6843_mss.xer4f
# (kept out of build/r4f/, which holds the single SDK-free image `fusegrasp metaimage` looks for).
ifeq ($(MMWAVE_SDK_INSTALL_PATH),)
$(error set MMWAVE_SDK_INSTALL_PATH to a TI mmWave SDK 3.x install)
endif
MMWAVE_SDK_DEVICE ?= iwr68xx
include $(MMWAVE_SDK_INSTALL_PATH)/ti/common/mmwave_sdk.mak

OUT      := build/iwr6843-sdk
GEN      := build/generated
SRC      := $(wildcard core/*.c) board/iwr6843/port_iwr6843.c board/iwr6843/r4f_pmu.c board/iwr6843/adcbuf_layout.c
OBJ      := $(patsubst %.c,$(OUT)/%.oer4f,$(SRC))
INC      := -icore -i$(GEN) -iboard/iwr6843 -iboard/armv7r -i$(MMWAVE_SDK_INSTALL_PATH)/packages \
            -i$(R4F_CODEGEN_INSTALL_PATH)/include
LIBS     := -llibsoc_xwr68xx.aer4f -llibuart_xwr68xx.aer4f -llibmmwave_xwr68xx.aer4f -llibmmwavelink_xwr68xx.aer4f \
            -llibadcbuf_xwr68xx.aer4f -llibpinmux_xwr68xx.aer4f -llibesm_xwr68xx.aer4f -llibcrc_xwr68xx.aer4f \
            -llibdma_xwr68xx.aer4f -llibosal_xwr68xx.aer4f

all: $(OUT)/fg_iwr6843_mss.xer4f

$(OUT)/%.oer4f: %.c
	@mkdir -p $(dir $@)
	$(R4F_CC) $(R4F_CFLAGS) --c99 $(INC) -DSOC_XWR68XX -DSUBSYS_MSS --output_file=$@ $<

$(OUT)/mss_configPkg: board/iwr6843/mss.cfg
	$(XS) --xdcpath="$(XDCPATH)" xdc.tools.configuro $(R4F_XSFLAGS) -o $@ $<

$(OUT)/fg_iwr6843_mss.xer4f: $(OBJ) $(OUT)/mss_configPkg
	$(R4F_LD) $(R4F_LDFLAGS) $(LIBS) -l$(OUT)/mss_configPkg/linker.cmd board/iwr6843/mss_linker.cmd $(OBJ) -o $@
