/* Functions shared between the firmware's own translation units (not part of the API). */
#ifndef GROUND_FIRMWARE_FW_INTERNAL_H
#define GROUND_FIRMWARE_FW_INTERNAL_H

#include "firmware/firmware.h"
#include "robotlink/messages.h"

/* Queue one message; priority frames may use the TX reserve. Returns 1 when queued. */
int fw_send(fw_state* fw, const rl_msg* msg, int priority);
void fw_send_event(fw_state* fw, uint8_t code, uint8_t arg, uint16_t detail);
void fw_send_ack(fw_state* fw, const rl_frame* f);
void fw_send_nack(fw_state* fw, const rl_frame* f, uint8_t reason, uint8_t field);

/* Motor command through the HAL, remembered for telemetry. */
void fw_set_motors(fw_state* fw, float left, float right);

/* Controlled stop along the path (ARMED: stopped at once). decel [m/s^2]. */
void fw_begin_stop(fw_state* fw, uint32_t now, uint8_t cause, float decel);

/* Handle one decoded frame received at HAL time now. */
void fw_handle_frame(fw_state* fw, const rl_frame* f, uint32_t now);

#endif
