#include <algorithm>

#include <fmt/core.h>

#include "ground/session/requests.hpp"

namespace ground::detail {

void RequestTracker::begin(wire::Message msg, std::uint16_t seq, Micros now) {
  Pending p;
  p.type = wire::type_of(msg);
  p.seqs.push_back(seq);
  p.tries = 1;
  p.last_try_us = now;
  p.msg = std::move(msg);
  pending_ = std::move(p);
}

void RequestTracker::tried(std::uint16_t seq, Micros now) {
  if (!pending_) return;
  pending_->seqs.push_back(seq);
  pending_->last_try_us = now;
}

bool RequestTracker::answers(std::uint8_t type, std::uint16_t seq) const {
  return pending_ && pending_->type == type &&
         std::find(pending_->seqs.begin(), pending_->seqs.end(), seq) != pending_->seqs.end();
}

RequestTracker::Retry RequestTracker::retry(Micros last_rx_us) {
  Pending& p = *pending_;
  const int max_tries = p.type == RL_MSG_HELLO ? hello_tries_ : ack_tries_;
  const bool heard =
      p.type == RL_MSG_HELLO && last_rx_us > p.last_try_us && p.heard_tries < hello_tries_;
  if (heard) ++p.heard_tries;
  if (heard || p.tries < max_tries) {
    if (!heard) ++p.tries;
    return {heard ? Retry::Kind::kHeard : Retry::Kind::kCounted, p.type, p.tries, max_tries,
            p.heard_tries};
  }
  const Retry out{Retry::Kind::kGiveUp, p.type, p.tries, max_tries, p.heard_tries};
  pending_.reset();
  return out;
}

RequestTracker::NackRoute RequestTracker::route(const wire::Nack& n, bool robot_moving) {
  if (!answers(n.acked_type, n.acked_seq)) return NackRoute::kIgnore;
  const bool bad_state = n.reason == RL_NACK_BAD_STATE;
  if (n.acked_type == RL_MSG_HELLO && bad_state) {
    // The robot's stop is bounded (about 3 s), and so is the patience for it.
    if (++pending_->busy_tries <= kHelloBadStateTries) {
      pending_->tries = std::max(1, pending_->tries - 1);
      return NackRoute::kBusyWait;
    }
    pending_.reset();
    return NackRoute::kBusyGiveUp;
  }
  if (n.acked_type == RL_MSG_START && bad_state && robot_moving) return NackRoute::kAlreadyStarted;
  pending_.reset();
  if (n.acked_type == RL_MSG_STOP && bad_state) return NackRoute::kNothingToStop;
  return NackRoute::kRefused;
}

std::string refusal_text(const wire::Nack& n) {
  std::string text = fmt::format("robot refused {}: {}", rl_type_name(n.acked_type),
                                 rl_nack_reason_text(n.reason));
  if (n.field != 0xFF) {
    const char* field = n.acked_type == RL_MSG_SET_PARAMS  ? rl_params_field_name(n.field)
                        : n.acked_type == RL_MSG_SET_GAINS ? rl_gains_field_name(n.field)
                                                           : "?";
    text += fmt::format(" (field {} '{}')", n.field, field);
  }
  return text;
}

}  // namespace ground::detail
