/* Functions shared between the firmware's own translation units (not part of the API). */
#ifndef GROUND_FIRMWARE_FW_INTERNAL_H
#define GROUND_FIRMWARE_FW_INTERNAL_H

#include "firmware/firmware.h"
#include "robotlink/messages.h"

/* Queue one message; priority frames may use the TX reserve. Returns 1 when queued. */
int fw_send(fw_state* fw, const rl_msg* msg, int priority);
/* Raise an EVENT: queued, sent by fw_flush_events (end of fw_service, fw_init). */
void fw_send_event(fw_state* fw, uint8_t code, uint8_t arg, uint16_t detail);
void fw_flush_events(fw_state* fw);
/* Replies built in the caller's scratch message m (overwritten). */
void fw_send_ack(fw_state* fw, rl_msg* m, const rl_frame* f);
void fw_send_nack(fw_state* fw, rl_msg* m, const rl_frame* f, uint8_t reason, uint8_t field);
/* The same in another header version (the refusal of a HELLO of that version). */
void fw_send_nack_v(fw_state* fw, rl_msg* m, const rl_frame* f, uint8_t reason, uint8_t field,
                    uint8_t version);

/* Read the UART (at most FW_RX_MAX_CHUNKS x FW_RX_CHUNK bytes) and handle every frame.
 * In its own translation unit from fw_service on purpose: the compiler cannot inline it
 * and so cannot stack its frame on top of the control tick's or the telemetry's. */
void fw_link_poll(fw_state* fw, uint32_t now);

/* Queue one TELEMETRY frame (low priority: dropped and counted if the TX ring is full). */
void fw_send_telemetry(fw_state* fw);

/* The control period [us], and a new one (between runs only: SET_PARAMS) with the next tick
 * rescheduled one new period after the last. */
uint32_t fw_control_period_us(const fw_state* fw);
void fw_set_control_period(fw_state* fw, uint16_t period_ms);

/* 1 in ARMED, RUNNING and STOPPING (a reference is active). */
int fw_run_active(uint8_t state);

/* Motor command through the HAL, remembered for telemetry. */
void fw_set_motors(fw_state* fw, float left, float right);

/* Controlled stop along the path (ARMED: stopped at once). decel [m/s^2]. */
void fw_begin_stop(fw_state* fw, uint32_t now, uint8_t cause, float decel);

/* Handle one decoded frame received at HAL time now. */
void fw_handle_frame(fw_state* fw, const rl_frame* f, uint32_t now);

#endif
