/* Setpoint ring buffer (contiguous indices, credit) and Hermite interpolation. */
#include "firmware/fw_setpoints.h"

#include <stddef.h>

void fw_sp_reset(fw_setpoints* sp) {
  uint8_t i;
  const rl_setpoint zero = {0, 0, 0, 0, 0, 0};
  for (i = 0; i < FW_SETPOINT_CAPACITY; ++i) {
    sp->ring[i] = zero;
  }
  sp->base_index = 0;
  sp->end_index = 0;
  sp->period_ms = 0;
  sp->head = 0;
  sp->count = 0;
  sp->end_known = 0;
  sp->gap_open = 0;
}

uint32_t fw_sp_next_index(const fw_setpoints* sp) { return sp->base_index + (uint32_t)sp->count; }

uint8_t fw_sp_free_slots(const fw_setpoints* sp) {
  return (uint8_t)(FW_SETPOINT_CAPACITY - (unsigned)sp->count);
}

static uint8_t slot_of(const fw_setpoints* sp, uint32_t offset) {
  return (uint8_t)(((uint32_t)sp->head + offset) % FW_SETPOINT_CAPACITY);
}

fw_sp_result fw_sp_push(fw_setpoints* sp, const rl_setpoints* msg, uint8_t* stored) {
  uint8_t i;
  uint32_t next = fw_sp_next_index(sp);
  uint32_t last;
  *stored = 0;
  if (msg->period_ms < 1u || msg->period_ms > 1000u ||
      (sp->period_ms != 0u && msg->period_ms != sp->period_ms)) {
    return FW_SP_BAD_PERIOD;
  }
  if (msg->count < 1u || msg->count > RL_SETPOINTS_MAX) {
    return FW_SP_OK; /* the codec never delivers this; nothing to store */
  }
  if (msg->first_index > next) {
    if (sp->gap_open) {
      return FW_SP_GAP_AGAIN;
    }
    sp->gap_open = 1u;
    return FW_SP_GAP;
  }
  sp->period_ms = msg->period_ms;
  last = msg->first_index + (uint32_t)msg->count - 1u;
  if (last >= next) {
    sp->gap_open = 0; /* this frame covers next_index: the gap (if any) is being filled */
  }
  for (i = 0; i < msg->count; ++i) {
    const uint32_t index = msg->first_index + (uint32_t)i;
    if (index < next) {
      continue; /* overlap: already held or already used */
    }
    if ((sp->end_known && index > sp->end_index) || sp->count >= FW_SETPOINT_CAPACITY) {
      break;
    }
    sp->ring[slot_of(sp, sp->count)] = msg->samples[i];
    sp->count = (uint8_t)(sp->count + 1u);
    ++next;
    *stored = (uint8_t)(*stored + 1u);
  }
  if ((msg->flags & RL_SPF_END) != 0u && !sp->end_known && last < next) {
    sp->end_known = 1u;
    sp->end_index = last;
  }
  return FW_SP_OK;
}

const rl_setpoint* fw_sp_get(const fw_setpoints* sp, uint32_t index) {
  uint32_t offset;
  if (index < sp->base_index) {
    return NULL;
  }
  offset = index - sp->base_index;
  if (offset >= (uint32_t)sp->count) {
    return NULL;
  }
  return &sp->ring[slot_of(sp, offset)];
}

void fw_sp_release_before(fw_setpoints* sp, uint32_t index) {
  uint32_t n;
  if (index <= sp->base_index) {
    return;
  }
  n = index - sp->base_index;
  if (n > (uint32_t)sp->count) {
    n = sp->count;
  }
  sp->head = slot_of(sp, n);
  sp->count = (uint8_t)((uint32_t)sp->count - n);
  sp->base_index += n;
}

void fw_sp_to_ref(const rl_setpoint* s, fw_ref* out) {
  out->p[0] = (float)s->x * FW_POS_LSB_M;
  out->p[1] = (float)s->y * FW_POS_LSB_M;
  out->v[0] = (float)s->vx * FW_VEL_LSB_MPS;
  out->v[1] = (float)s->vy * FW_VEL_LSB_MPS;
  out->a[0] = (float)s->ax * FW_ACC_LSB_MPS2;
  out->a[1] = (float)s->ay * FW_ACC_LSB_MPS2;
}

void fw_hermite(float dp, float m0, float m1, float h, float u, float* p_off, float* v) {
  const float u2 = u * u;
  const float u3 = u2 * u;
  const float h01 = 3.0f * u2 - 2.0f * u3;
  const float h10 = u3 - 2.0f * u2 + u;
  const float h11 = u3 - u2;
  const float d01 = 6.0f * u - 6.0f * u2;
  const float d10 = 3.0f * u2 - 4.0f * u + 1.0f;
  const float d11 = 3.0f * u2 - 2.0f * u;
  *p_off = dp * h01 + h * (h10 * m0 + h11 * m1);
  *v = dp * d01 / h + d10 * m0 + d11 * m1;
}

void fw_sp_interpolate(const rl_setpoint* a, const rl_setpoint* b, float h, float u, fw_ref* out) {
  fw_ref ra;
  fw_ref rb;
  float off;
  const float dx = (float)fw_diff_i32(b->x, a->x) * FW_POS_LSB_M;
  const float dy = (float)fw_diff_i32(b->y, a->y) * FW_POS_LSB_M;
  fw_sp_to_ref(a, &ra);
  fw_sp_to_ref(b, &rb);
  fw_hermite(dx, ra.v[0], rb.v[0], h, u, &off, &out->v[0]);
  out->p[0] = ra.p[0] + off;
  fw_hermite(dy, ra.v[1], rb.v[1], h, u, &off, &out->v[1]);
  out->p[1] = ra.p[1] + off;
  out->a[0] = (1.0f - u) * ra.a[0] + u * rb.a[0];
  out->a[1] = (1.0f - u) * ra.a[1] + u * rb.a[1];
}
