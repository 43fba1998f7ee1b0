/* Layout of the firmware's whole state: one statically sized struct, no heap.
 *
 * The emulator (or the robot's main) owns one fw_state, typically static; the firmware
 * keeps nothing anywhere else. Fields are the firmware's business: read them through the
 * accessors of firmware.h. sizeof(fw_state) <= FW_STATIC_RAM_BUDGET is asserted at
 * compile time in firmware.c and in the tests. */
#ifndef GROUND_FIRMWARE_FW_STATE_H
#define GROUND_FIRMWARE_FW_STATE_H

#include <stdint.h>

#include "firmware/fw_config.h"
#include "firmware/fw_estimator.h"
#include "firmware/fw_h2.h"
#include "firmware/fw_kanayama.h"
#include "firmware/fw_math.h"
#include "firmware/fw_model.h"
#include "firmware/fw_setpoints.h"
#include "firmware/fw_txq.h"
#include "firmware/hal.h"
#include "robotlink/frame.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Counters for the emulator, benchmarks and tests (all saturate in practice never: 32 bit). */
typedef struct fw_stats {
  uint32_t control_ticks;
  uint32_t control_overruns;     /* ticks more than one period late (schedule re-based) */
  uint32_t saturated_ticks;      /* control ticks with a clipped motor command */
  uint32_t tx_frames;            /* frames queued */
  uint32_t tx_dropped_telemetry; /* telemetry frames that did not fit the TX ring */
  uint32_t tx_dropped_priority;  /* ACK/NACK/EVENT/... that did not fit (0 unless flooded),
                                    EVENTs beyond FW_EVENT_QUEUE in one service included */
  uint32_t rx_frames;            /* frames handled (bad frames: see the decoder's stats) */
  uint32_t rx_ignored;           /* robot->ground types and setpoints during ESTOP */
  uint16_t setpoint_gaps;        /* SETPOINT_GAP events */
  uint16_t nacks;                /* NACKs sent */
  /* Times the odometry origin was reset (each accepted HELLO): a simulator that keeps the
   * truth in its own frame notes its pose whenever this changes (the reset happens inside
   * that fw_service call, at the pose the robot has then). */
  uint16_t pose_resets;
} fw_stats;

/* EVENTs raised anywhere (the control tick, a stop, a handler) wait here and are sent from
 * the top of fw_service, so that no deep call path carries a message on its stack. */
typedef struct fw_event_queue {
  uint8_t code[FW_EVENT_QUEUE];
  uint8_t arg[FW_EVENT_QUEUE];
  uint16_t detail[FW_EVENT_QUEUE];
  uint8_t count;
} fw_event_queue;

/* Stop causes (EVENT STOPPED arg). */
#define FW_STOP_CAUSE_COMMAND 0u
#define FW_STOP_CAUSE_WATCHDOG 1u
#define FW_STOP_CAUSE_UNDERRUN 2u
#define FW_STOP_CAUSE_HELLO 3u

/* The current run: trajectory clock, time scaling, last reference and command. */
typedef struct fw_run {
  uint32_t t0_us;         /* HAL time of trajectory time 0 (set at START) */
  uint32_t traj_index;    /* trajectory time = traj_index * period + traj_sub_us */
  uint32_t traj_sub_us;   /* [us], < period */
  uint32_t stop_start_us; /* HAL time the stop began */
  float sigma;            /* dtau/dt in [0, 1]: 1 while RUNNING, falls while STOPPING */
  float stop_speed;       /* reference speed the stop allows now [m/s] */
  float decel;            /* stop deceleration [m/s^2] */
  float ref_speed;        /* |reference velocity| at the last tick [m/s] */
  float traj_time_s;      /* trajectory time at the last tick [s] (negative while ARMED) */
  float ref_p[2];         /* reference of C at the last tick [m] */
  float err[2];           /* p - p_r of C at the last tick [m] */
  float volts[2];         /* last motor command, left, right [V] */
  uint8_t stop_cause;     /* FW_STOP_CAUSE_* */
  uint8_t holding;        /* reference frozen at rest (trajectory end, underrun, sigma = 0) */
  uint8_t saturated;      /* a command was clipped since the last telemetry */
  uint8_t sat_event_sent; /* EVENT SATURATION already sent in this run */
} fw_run;

typedef struct fw_state {
  const fw_hal* hal; /* not owned; must outlive the state */
  uint32_t robot_id;
  uint32_t session_id;    /* from the last accepted HELLO */
  uint32_t last_tick_us;  /* HAL time of the last control tick */
  uint32_t next_tick_us;  /* HAL time the next control tick is due */
  uint32_t next_telem_us; /* HAL time the next telemetry is due */
  uint32_t last_rx_us;    /* HAL time of the last valid frame (watchdog) */
  uint32_t ms_ref_us;     /* HAL time that corresponds to time_ms */
  uint32_t time_ms;       /* robot time [ms], wraps after 49.7 days */
  uint16_t telemetry_period_ms;
  uint16_t watchdog_ms;
  uint16_t control_period_ms; /* [ms] the control tick's period (SET_PARAMS, 5..50) */
  uint16_t tx_seq;            /* header seq of the next frame sent */
  uint16_t latched;           /* RL_TF_UNDERRUN | RL_TF_WATCHDOG | RL_TF_TRAJ_DONE */
  uint8_t state;              /* rl_robot_state */
  uint8_t session;            /* a HELLO has been accepted */
  uint8_t params_ok;
  uint8_t gains_ok;
  uint8_t controller; /* rl_controller */
  uint8_t ticked;     /* at least one control tick since fw_init */
  fw_model model;
  fw_h2_gains h2;
  fw_h2i_gains h2i;
  fw_kan_gains kan;
  /* The running controller's state, reset at START for the controller then configured
   * (SET_GAINS is refused during a run, so only one of them is ever live). */
  union {
    fw_h2i_state h2i;
    fw_kan_state kan;
  } ctl;
  fw_estimator est;
  fw_run run;
  fw_setpoints sp;
  fw_txq txq;
  fw_event_queue events;
  rl_decoder dec;
  fw_stats stats;
} fw_state;

#ifdef __cplusplus
}
#endif
#endif
