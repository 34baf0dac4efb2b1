/* The IWR6843 MSS port against TI's mmWave SDK 3.x (SYS/BIOS): compiled only by board/iwr6843/sdk.mk
 * with MMWAVE_SDK_INSTALL_PATH set. NOT BUILT, NOT RUN: written against the SDK 3.x API as documented,
 * never compiled against an SDK and never run on a board (firmware/README.md). Every SDK call and
 * unit conversion below is a place to check first on hardware.
 *
 * Tasks and interrupts:
 *   cli task     UART-A (115200): bytes -> fg_app_cli_input (the SDK's UART driver in polling-read mode,
 *                echo off: the core echoes, as the SDK's CLI does)
 *   mmwave task  MMWave_execute() loop (the mmWave control's message pump)
 *   chirp ISR    ADCBUF chirp available: gather the ping or pong half (adcbuf_layout.c) and
 *                fg_app_adc_chirp() in frame order; after the frame's last chirp, post the frame task
 *   frame ISR    frame start: the PMU tick latched as the frame's start time
 *   frame task   fg_app_adc_frame_end(): process, pack, hand to the tx task
 *   tx task      UART-B (data, 921600 default): UART_write of one frame at a time; a frame offered while
 *                the previous one is still being sent is dropped and counted (fg_app stats)
 */
#include <stdint.h>
#include <string.h>

#include <ti/common/sys_common.h>
#include <ti/control/mmwave/mmwave.h>
#include <ti/drivers/adcbuf/ADCBuf.h>
#include <ti/drivers/esm/esm.h>
#include <ti/drivers/pinmux/pinmux.h>
#include <ti/drivers/soc/soc.h>
#include <ti/drivers/uart/UART.h>
#include <ti/sysbios/BIOS.h>
#include <ti/sysbios/knl/Semaphore.h>
#include <ti/sysbios/knl/Task.h>

#include "adcbuf_layout.h"
#include "app.h"
#include "r4f_pmu.h"
#include "radar_cfg.h"

#define MSS_SYS_VCLK 200000000u
#define ADCBUF_HALF_BYTES 0x4000u           /* ping and pong halves of the 32 KiB ADC buffer */

typedef struct {
    SOC_Handle soc;
    UART_Handle cli, data;
    MMWave_Handle mmwave;
    ADCBuf_Handle adcbuf;
    Semaphore_Handle frame_sem, tx_sem;
    adcbuf_layout layout;
    const volatile uint8_t *ping;
    uint32_t chirp_in_frame, chirps_per_frame, chirps_in_half;
    volatile uint32_t frame_start_ticks, pending_frame_ticks;
    volatile int running, tx_busy;
    uint8_t tx_buf[FG_APP_TX_BYTES];
    size_t tx_len;
    int16_t chirp[4 * FG_APP_MAX_N * 2];
    fg_iq_order iq_order;
} iwr_ctx;

static iwr_ctx g_iwr;
static fg_app g_app;

/* -------------------------------------------------------------------- board port */

static void p_cli(void *ctx, const uint8_t *p, size_t n) { UART_writePolling(((iwr_ctx *)ctx)->cli, p, n); }

static int p_data(void *ctx, const uint8_t *p, size_t n)
{
    iwr_ctx *c = (iwr_ctx *)ctx;
    if (c->tx_busy || n > sizeof c->tx_buf)
        return -1;
    memcpy(c->tx_buf, p, n);
    c->tx_len = n;
    c->tx_busy = 1;
    Semaphore_post(c->tx_sem);
    return 0;
}

static int p_baud(void *ctx, uint32_t baud)
{
    iwr_ctx *c = (iwr_ctx *)ctx;
    UART_Params prm;
    if (c->tx_busy)
        return -1;
    UART_close(c->data);
    UART_Params_init(&prm);
    prm.clockFrequency = MSS_SYS_VCLK;
    prm.baudRate = baud;
    prm.isPinMuxDone = 1;
    c->data = UART_open(1, &prm);
    return c->data ? 0 : -1;
}

/* fg_radar_cfg -> mmWaveLink structures (units: TI's rl*Cfg_t documentation) */
static void to_profile(const fg_profile_cfg *p, rlProfileCfg_t *o)
{
    memset(o, 0, sizeof *o);
    o->profileId = (rlUInt16_t)p->id;
    o->startFreqConst = (rlUInt32_t)(p->start_freq_ghz * (1u << 26) / 3.6);       /* 3.6 GHz / 2^26 per LSB */
    o->idleTimeConst = (rlUInt32_t)(p->idle_time_us * 100.0);                      /* 10 ns */
    o->adcStartTimeConst = (rlUInt32_t)(p->adc_start_time_us * 100.0);
    o->rampEndTime = (rlUInt32_t)(p->ramp_end_time_us * 100.0);
    o->txOutPowerBackoffCode = (rlUInt32_t)p->tx_out_power;
    o->txPhaseShifter = (rlUInt32_t)p->tx_phase_shifter;
    o->freqSlopeConst = (rlInt16_t)(p->freq_slope_mhz_per_us * (1u << 26) / (3.6e3 * 900.0));
    o->txStartTime = (rlInt32_t)(p->tx_start_time_us * 100.0);
    o->numAdcSamples = (rlUInt16_t)p->num_adc_samples;
    o->digOutSampleRate = (rlUInt16_t)p->dig_out_sample_rate_ksps;
    o->hpfCornerFreq1 = (rlUInt8_t)p->hpf_corner_freq1;
    o->hpfCornerFreq2 = (rlUInt8_t)p->hpf_corner_freq2;
    o->rxGain = (rlUInt16_t)p->rx_gain;
}

static int p_adc_start(void *ctx, const fg_adc_layout *l)
{
    iwr_ctx *c = (iwr_ctx *)ctx;
    const fg_radar_cfg *cfg = &g_app.cli.active;   /* validated by fg_cfg_check before this call */
    MMWave_CtrlCfg ctrl;
    MMWave_CalibrationCfg cal;
    MMWave_ProfileHandle prof;
    rlProfileCfg_t rp;
    rlChirpCfg_t rc;
    ADCBuf_dataFormat fmt;
    ADCBuf_RxChanConf chan;
    int32_t err;
    long k;
    uint32_t r, thr = (uint32_t)cfg->adcbuf_chirp_threshold;
    memset(&ctrl, 0, sizeof ctrl);
    if (MMWave_flushCfg(c->mmwave, &err) < 0)
        return -1;
    ctrl.dfeDataOutputMode = MMWave_DFEDataOutputMode_FRAME;
    to_profile(g_app.d.profile, &rp);
    prof = MMWave_addProfile(c->mmwave, &rp, &err);
    if (!prof)
        return -1;
    for (k = cfg->frame_chirp_start; k <= cfg->frame_chirp_end; k++) {
        const fg_chirp_cfg *ch = &cfg->chirps[k];
        memset(&rc, 0, sizeof rc);
        rc.chirpStartIdx = (rlUInt16_t)k;
        rc.chirpEndIdx = (rlUInt16_t)k;
        rc.profileId = (rlUInt16_t)ch->profile_id;
        rc.txEnable = (rlUInt16_t)ch->tx_enable;
        if (!MMWave_addChirp(prof, &rc, &err))
            return -1;
    }
    ctrl.u.frameCfg.profileHandle[0] = prof;
    ctrl.u.frameCfg.frameCfg.chirpStartIdx = (rlUInt16_t)cfg->frame_chirp_start;
    ctrl.u.frameCfg.frameCfg.chirpEndIdx = (rlUInt16_t)cfg->frame_chirp_end;
    ctrl.u.frameCfg.frameCfg.numLoops = (rlUInt16_t)cfg->frame_loops;
    ctrl.u.frameCfg.frameCfg.numFrames = (rlUInt16_t)cfg->frame_count;
    ctrl.u.frameCfg.frameCfg.numAdcSamples = (rlUInt16_t)(2u * l->num_samples);   /* complex: 2 per sample */
    ctrl.u.frameCfg.frameCfg.framePeriodicity = (rlUInt32_t)(cfg->frame_period_ms * 1e6 / 5.0);   /* 5 ns */
    ctrl.u.frameCfg.frameCfg.triggerSelect = (rlUInt16_t)cfg->frame_trigger_select;
    ctrl.u.frameCfg.frameCfg.frameTriggerDelay = (rlUInt32_t)(cfg->frame_trigger_delay_ms * 1e6 / 5.0);
    if (MMWave_config(c->mmwave, &ctrl, &err) < 0)
        return -1;
    /* ADC buffer: complex, non-interleaved, SampleSwap from adcbufCfg, chirp threshold */
    memset(&fmt, 0, sizeof fmt);
    fmt.adcOutFormat = 0;
    fmt.sampleInterleave = (uint8_t)cfg->adcbuf_sample_swap;
    fmt.channelInterleave = 1;
    if (ADCBuf_control(c->adcbuf, ADCBufMMWave_CMD_CONF_DATA_FORMAT, &fmt) < 0)
        return -1;
    if (adcbuf_layout_init(&c->layout, l->num_samples, l->num_rx, thr, ADCBUF_HALF_BYTES) != FG_OK)
        return -1;
    for (r = 0; r < l->num_rx; r++) {
        memset(&chan, 0, sizeof chan);
        chan.channel = (uint8_t)r;
        chan.offset = (uint16_t)c->layout.chan_offset[r];
        if (ADCBuf_control(c->adcbuf, ADCBufMMWave_CMD_CHANNEL_ENABLE, &chan) < 0)
            return -1;
    }
    if (ADCBuf_control(c->adcbuf, ADCBufMMWave_CMD_SET_PING_CHIRP_THRESHHOLD, &thr) < 0
        || ADCBuf_control(c->adcbuf, ADCBufMMWave_CMD_SET_PONG_CHIRP_THRESHHOLD, &thr) < 0)
        return -1;
    c->ping = (const volatile uint8_t *)ADCBuf_getChanBufAddr(c->adcbuf, 0, &err);
    c->chirps_per_frame = l->chirps_per_frame;
    c->chirps_in_half = thr;
    c->chirp_in_frame = 0;
    c->iq_order = l->iq_order;
    memset(&cal, 0, sizeof cal);
    cal.dfeDataOutputMode = MMWave_DFEDataOutputMode_FRAME;
    cal.u.chirpCalibrationCfg.enableCalibration = true;
    cal.u.chirpCalibrationCfg.enablePeriodicity = true;
    cal.u.chirpCalibrationCfg.periodicTimeInFrames = 10u;
    c->running = 1;
    if (MMWave_start(c->mmwave, &cal, &err) < 0) {
        c->running = 0;
        return -1;
    }
    return 0;
}

static void p_adc_stop(void *ctx)
{
    iwr_ctx *c = (iwr_ctx *)ctx;
    int32_t err;
    c->running = 0;
    (void)MMWave_stop(c->mmwave, &err);
}

static const char k_sdk_version[] = "03.06.00.00";   /* the SDK this port was written against */

static const fg_board_port k_port = {"iwr6843", k_sdk_version, &g_iwr, R4F_TICK_RATE_HZ, r4f_ticks32, p_cli,
                                     p_data, p_baud, p_adc_start, p_adc_stop};

/* -------------------------------------------------------------------- interrupts and tasks */

static void chirp_isr(uintptr_t arg)
{
    iwr_ctx *c = (iwr_ctx *)arg;
    uint32_t k;
    if (!c->running)
        return;
    /* chirp thresholds alternate ping and pong halves; each holds chirps_in_half chirps */
    for (k = 0; k < c->chirps_in_half && c->chirp_in_frame < c->chirps_per_frame; k++) {
        const uint32_t group = c->chirp_in_frame / c->chirps_in_half;
        const volatile uint8_t *half = c->ping + (group & 1u) * ADCBUF_HALF_BYTES;
        adcbuf_gather_chirp(&c->layout, half, k, c->chirp);
        (void)fg_app_adc_chirp(&g_app, c->chirp_in_frame, c->chirp, c->iq_order);
        c->chirp_in_frame++;
        if (c->chirp_in_frame == c->chirps_per_frame) {   /* all in: process it now */
            c->pending_frame_ticks = c->frame_start_ticks;
            Semaphore_post(c->frame_sem);
        }
    }
}

static void frame_start_isr(uintptr_t arg)
{
    iwr_ctx *c = (iwr_ctx *)arg;
    const uint32_t now = r4f_ticks32(NULL);
    if (!c->running)
        return;
    /* (a frame whose chirps stopped short is counted by fg_app when the next one's chirp 0 arrives) */
    c->frame_start_ticks = now;
    c->chirp_in_frame = 0;
}

static void frame_task(UArg a0, UArg a1)
{
    (void)a0;
    (void)a1;
    for (;;) {
        Semaphore_pend(g_iwr.frame_sem, BIOS_WAIT_FOREVER);
        (void)fg_app_adc_frame_end(&g_app, g_iwr.pending_frame_ticks);
    }
}

static void tx_task(UArg a0, UArg a1)
{
    (void)a0;
    (void)a1;
    for (;;) {
        Semaphore_pend(g_iwr.tx_sem, BIOS_WAIT_FOREVER);
        UART_write(g_iwr.data, g_iwr.tx_buf, g_iwr.tx_len);
        g_iwr.tx_busy = 0;
    }
}

static void mmwave_task(UArg a0, UArg a1)
{
    int32_t err;
    (void)a0;
    (void)a1;
    for (;;)
        (void)MMWave_execute(g_iwr.mmwave, &err);
}

static void cli_task(UArg a0, UArg a1)
{
    uint8_t ch;
    (void)a0;
    (void)a1;
    fg_app_banner(&g_app);
    for (;;) {
        if (UART_read(g_iwr.cli, &ch, 1) == 1)
            fg_app_cli_input(&g_app, &ch, 1);
        fg_app_idle(&g_app);
    }
}

static void init_task(UArg a0, UArg a1)
{
    UART_Params up;
    MMWave_InitCfg mi;
    MMWave_OpenCfg mo;
    ADCBuf_Params ap;
    Task_Params tp;
    int32_t err;
    (void)a0;
    (void)a1;
    r4f_ticks_init();
    /* MSS UART-A (CLI) and UART-B (data) pins of the xWR68xx */
    Pinmux_Set_OverrideCtrl(SOC_XWR68XX_PINN5_PADBE, PINMUX_OUTEN_RETAIN_HW_CTRL, PINMUX_INPEN_RETAIN_HW_CTRL);
    Pinmux_Set_FuncSel(SOC_XWR68XX_PINN5_PADBE, SOC_XWR68XX_PINN5_PADBE_MSS_UARTA_TX);
    Pinmux_Set_OverrideCtrl(SOC_XWR68XX_PINN4_PADBD, PINMUX_OUTEN_RETAIN_HW_CTRL, PINMUX_INPEN_RETAIN_HW_CTRL);
    Pinmux_Set_FuncSel(SOC_XWR68XX_PINN4_PADBD, SOC_XWR68XX_PINN4_PADBD_MSS_UARTA_RX);
    Pinmux_Set_OverrideCtrl(SOC_XWR68XX_PINF14_PADAJ, PINMUX_OUTEN_RETAIN_HW_CTRL, PINMUX_INPEN_RETAIN_HW_CTRL);
    Pinmux_Set_FuncSel(SOC_XWR68XX_PINF14_PADAJ, SOC_XWR68XX_PINF14_PADAJ_MSS_UARTB_TX);
    UART_init();
    UART_Params_init(&up);
    up.clockFrequency = MSS_SYS_VCLK;
    up.baudRate = 115200;
    up.isPinMuxDone = 1;
    up.readEcho = UART_ECHO_OFF;          /* the CLI core echoes each line itself */
    up.readReturnMode = UART_RETURN_FULL;
    g_iwr.cli = UART_open(0, &up);
    up.baudRate = 921600;
    g_iwr.data = UART_open(1, &up);

    memset(&mi, 0, sizeof mi);
    mi.domain = MMWave_Domain_MSS;
    mi.socHandle = g_iwr.soc;
    mi.cfgMode = MMWave_ConfigurationMode_FULL;
    mi.executionMode = MMWave_ExecutionMode_ISOLATION;
    mi.linkCRCCfg.useCRCDriver = 1U;
    mi.linkCRCCfg.crcChannel = CRC_Channel_CH1;
    g_iwr.mmwave = MMWave_init(&mi, &err);
    memset(&mo, 0, sizeof mo);
    mo.freqLimitLow = 600U;               /* 0.1 GHz units: 60..64 GHz (limits table rf.freq_*) */
    mo.freqLimitHigh = 640U;
    mo.defaultAsyncEventHandler = MMWave_DefaultAsyncEventHandler_MSS;
    mo.chCfg.rxChannelEn = 0xFU;
    mo.chCfg.txChannelEn = 0x5U;
    mo.adcOutCfg.fmt.b2AdcBits = 2U;      /* 16 bit */
    mo.adcOutCfg.fmt.b2AdcOutFmt = 1U;    /* complex 1x */
    (void)MMWave_open(g_iwr.mmwave, &mo, NULL, &err);

    ADCBuf_Params_init(&ap);
    ap.source = ADCBUF_SOURCE_DFE;
    ap.chirpThresholdPing = 1;
    ap.chirpThresholdPong = 1;
    ap.continousMode = 0;
    g_iwr.adcbuf = ADCBuf_open(0, &ap);
    (void)SOC_registerInterrupt(g_iwr.soc, SOC_XWR68XX_MSS_CHIRP_AVAIL_IRQ, chirp_isr, (uintptr_t)&g_iwr, &err);
    (void)SOC_registerInterrupt(g_iwr.soc, SOC_XWR68XX_MSS_FRAME_START_INT, frame_start_isr, (uintptr_t)&g_iwr,
                                &err);

    g_iwr.frame_sem = Semaphore_create(0, NULL, NULL);
    g_iwr.tx_sem = Semaphore_create(0, NULL, NULL);
    fg_app_init(&g_app, &k_port);
    Task_Params_init(&tp);
    tp.stackSize = 4 * 1024;
    tp.priority = 5;
    Task_create(mmwave_task, &tp, NULL);
    tp.priority = 4;
    tp.stackSize = 12 * 1024;             /* sensorStart designs the S-G filter on this stack */
    Task_create(cli_task, &tp, NULL);
    tp.priority = 3;
    tp.stackSize = 4 * 1024;
    Task_create(frame_task, &tp, NULL);
    tp.priority = 2;
    Task_create(tx_task, &tp, NULL);
}

int main(void)
{
    SOC_Cfg sc;
    Task_Params tp;
    int32_t err;
    ESM_init(0U);
    memset(&sc, 0, sizeof sc);
    sc.clockCfg = SOC_SysClock_INIT;
    g_iwr.soc = SOC_init(&sc, &err);
    Task_Params_init(&tp);
    tp.stackSize = 4 * 1024;
    Task_create(init_task, &tp, NULL);
    BIOS_start();
    return 0;
}
