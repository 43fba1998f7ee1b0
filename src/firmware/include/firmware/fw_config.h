/* Compile-time configuration of the robot firmware: rates, sizes and defaults.
 *
 * Every figure the firmware schedules or sizes by is here, once. Integer constants carry
 * a u/ul suffix so that they keep their meaning where int is 16 bits (XC16). */
#ifndef GROUND_FIRMWARE_FW_CONFIG_H
#define GROUND_FIRMWARE_FW_CONFIG_H

#include <stdint.h>

#define FW_VERSION_MAJOR 1
#define FW_VERSION_MINOR 0
#define FW_VERSION_PATCH 0

/* Control period: SET_PARAMS control_period_ms (5..50 ms) sets it at run time; this until the
 * first SET_PARAMS. HELLO_ACK reports the current one as a rate, 1000 / period rounded. */
#define FW_DEFAULT_CONTROL_PERIOD_MS 10u /* 100 Hz control */
/* Samples in the window, reported in HELLO_ACK (<= 255: free_slots is a u8). 43: 0.86 s of
 * samples at the 20 ms period, room for the ground's 0.8 s lead (42 samples), which bridges the
 * outage scenario's stacked outages; as many as the RAM budget leaves (16 B a sample); the
 * held bitmap is kept in 32-bit words, and TELEMETRY's held_mask reports its first 32 bits. */
#define FW_SETPOINT_CAPACITY 43u
#define FW_STATIC_RAM_BUDGET 1536u /* bytes: sizeof(fw_state) must not exceed this */

/* Link. */
#define FW_DEFAULT_TELEMETRY_MS 20u /* the telemetry schedule until SET_PARAMS says otherwise */
/* ... of which only one frame every FW_IDLE_TELEMETRY_MS goes until the first SET_PARAMS (the
 * idle period, PROTOCOL.md 8.1, a multiple of the default): 70 B every 200 ms is 36.5 % of a
 * 9600 baud line, so the ground's link plan, which only SET_PARAMS can carry, holds from the
 * first frame; and 5 frames in the ground's 1 s link timeout while a lost SET_PARAMS is
 * retried. */
#define FW_IDLE_TELEMETRY_MS 200u
#define FW_DEFAULT_WATCHDOG_MS 500u /* no valid frame for this long while ARMED/RUNNING: stop */
#define FW_RX_CHUNK 32u             /* bytes read from the UART per hal->uart_read call */
#define FW_RX_MAX_CHUNKS 16u        /* at most 512 bytes handled per fw_service call */
#define FW_TXQ_SIZE 200u            /* outgoing byte ring: two telemetry frames + the reserve */
/* Bytes of the TX ring that telemetry may not use, so that ACK/NACK/EVENT/HELLO_ACK/PONG
 * (at most 28 bytes each on the wire) always find room behind two queued telemetry frames. */
#define FW_TXQ_CONTROL_RESERVE 60u
#define FW_EVENT_QUEUE 8u        /* EVENTs raised within one fw_service call, sent at its end */
#define FW_TELEMETRY_PAYLOAD 62u /* rl_telemetry on the wire (checked by a test) */
/* Largest frame the robot sends (TELEMETRY): COBS(body) + delimiter. */
#define FW_TX_MAX_FRAME \
  (RL_COBS_MAX_ENCODED(RL_HEADER_SIZE + FW_TELEMETRY_PAYLOAD + RL_CRC_SIZE) + 1u)

/* Stops. */
#define FW_DEFAULT_DECEL_MPS2 1.0f /* watchdog, underrun and HELLO-while-running stops */
#define FW_STOP_MIN_DECEL_MM_S2 50u
#define FW_STOP_MAX_DECEL_MM_S2 10000u
#define FW_STOP_TIMEOUT_US \
  ((uint32_t)3000000ul)         /* a stop still unfinished after 3 s ends at 0 V anyway */
#define FW_REST_SPEED_MPS 0.02f /* at rest: |v| below this ... */
#define FW_REST_RATE_RADPS 0.2f /* ... and |omega| below this */

/* Control tick: a dt beyond FW_MAX_TICK_DT_PERIODS control periods (a stalled main loop) is
 * clamped, so that one late tick cannot integrate a huge step into the estimator or the PI
 * loops. */
#define FW_MAX_TICK_DT_PERIODS 2u

/* Estimator. */
/* The velocity observers' error poles (fw_estimator.h): exp(-FW_VEL_OBS_RADPS dt), but never
 * faster than exp(-FW_VEL_OBS_MAX_WT) per tick: at the 20 ms period 40 rad/s (0.8 per tick) made
 * H2's velocity loop saturate 82 % of the time on the reference scenario, 0.4 per tick 0 %. */
#define FW_VEL_OBS_RADPS 40.0f
#define FW_VEL_OBS_MAX_WT 0.4f
#define FW_HEADING_CROSSOVER 1.0f /* rad/s: crossover gyro / wheels (INS yaw not usable) */
#define FW_REST_MS 100u           /* [ms] without an encoder count: at rest (any period) */
#define FW_REST_BIAS_TAU_S 0.1f   /* [s] gyro bias learning at rest */
#define FW_GYRO_BIAS_MAX 0.5f     /* rad/s: clamp of the gyro bias estimate */
/* Heading from the INS yaw (fw_estimator.h). */
#define FW_YAW_CROSSOVER 1.0f    /* rad/s: complementary filter crossover gyro / INS yaw */
#define FW_YAW_ALIGN_MIN 10u     /* rest samples averaged before the INS yaw is used */
#define FW_YAW_ALIGN_TAU_S 5.0f  /* [s] the offset average's memory once it holds that much */
#define FW_YAW_GATE_RAD 0.2f     /* |yaw innovation| used per tick at most (a wild reading) */
#define FW_INS_TIMEOUT_MS 50u    /* no valid INS reading for this long: INS lost (EVENT) */
#define FW_INS_REJOIN_MS 200u    /* valid again this long (consecutive): INS restored (EVENT) */
#define FW_INS_REFRAME_RAD 0.35f /* mean yaw innovation at rejoin beyond this: re-align */

#endif
