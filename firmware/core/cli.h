/* The mmWave SDK out-of-box demo CLI (command set, replies, prompt and error strings as the SDK's
 * CLI prints them), on a byte stream: fg_cli_input() takes whatever the UART delivered, assembles
 * lines and runs each one. Replies go through the ``write`` callback. docs/cli.md lists every command.
 *
 * Per line:  echo of the line, "\r\n", the command's own lines, then "Done" (handler returned 0) or
 * "Error <code>" (handler failed), then the prompt "mmwDemo:/>". Comment lines ("%...") answer
 * "Skipped"; unknown commands "'<cmd>' is not recognized as a CLI command". Lines are at most
 * FG_CLI_LINE_MAX characters (the SDK's 256-byte buffer); a longer line, or one damaged by an input
 * overrun, is refused as a whole, never run in part. */
#ifndef CLI_H
#define CLI_H

#include <stdbool.h>
#include "radar_cfg.h"

#define FG_CLI_LINE_MAX 255u
#define FG_CLI_MAX_ARGS 40u
#define FG_CLI_OUT_MAX 1024u
#define FG_CLI_PROMPT "mmwDemo:/>"

typedef enum { FG_SENSOR_INIT = 0, FG_SENSOR_STOPPED = 1, FG_SENSOR_STARTED = 2 } fg_sensor_state;

/** What the CLI asks of the application (the firmware's app layer, or a test stub). */
typedef struct {
    /** Validate ``cfg`` against the board and start streaming; 0, or <0 with a message in err. */
    int (*start)(void *ctx, const fg_radar_cfg *cfg, fg_strbuf *err);
    void (*stop)(void *ctx);
    /** Switch the data UART to ``baud``; 0 or <0 with a message (a bridge that cannot). */
    int (*set_data_baud)(void *ctx, long baud, fg_strbuf *err);
    /** configDataPort ackPing: send the 16-byte 0xFF acknowledgement on the data port. */
    void (*data_ack_ping)(void *ctx);
    /** Extra queryDemoStatus lines (frames, drops, processing time); may be NULL. */
    void (*status)(void *ctx, fg_strbuf *out);
    /** The board's name and the SDK version line of `version` ("00.00.00.00" without the SDK). */
    const char *board_name;
    const char *sdk_version;
} fg_cli_hooks;

typedef void (*fg_cli_write_fn)(void *ctx, const char *s, size_t n);

typedef struct {
    const fg_cli_hooks *hooks;
    void *hook_ctx;
    fg_cli_write_fn write;
    void *write_ctx;
    bool echo;

    fg_radar_cfg staged;        /**< what the configuration commands set */
    fg_radar_cfg active;        /**< the configuration of the last successful sensorStart */
    uint32_t pending;           /**< FG_HAVE_* bits given since boot or the last successful start */
    fg_sensor_state state;

    char line[FG_CLI_LINE_MAX + 1];
    size_t line_len;
    size_t line_chars;          /**< characters of the current line, including those past the buffer */
    uint32_t line_lost;         /**< input bytes lost (overrun) while this line was arriving */
    bool last_cr;

    char out_mem[FG_CLI_OUT_MAX];
    fg_strbuf out;

    uint32_t lines, errors, warnings, overrun_bytes;
} fg_cli;

void fg_cli_init(fg_cli *cli, const fg_cli_hooks *hooks, void *hook_ctx, fg_cli_write_fn write, void *write_ctx);
/** The start-up banner and the first prompt. */
void fg_cli_banner(fg_cli *cli);
/** Feed received bytes; runs every line they complete. */
void fg_cli_input(fg_cli *cli, const uint8_t *data, size_t n);
/** The port lost ``n`` input bytes (UART overrun): the line they belonged to will be refused. */
void fg_cli_input_lost(fg_cli *cli, uint32_t n);
/** Run one line (without its terminator) as if typed. */
void fg_cli_run_line(fg_cli *cli, const char *line);
/** The application stopped the sensor by itself (numFrames reached): state becomes STOPPED. */
void fg_cli_sensor_stopped(fg_cli *cli);

#endif /* CLI_H */
