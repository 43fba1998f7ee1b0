// Codec throughput: telemetry frames encoded and decoded per second on one core.
// Target (DESIGN.md section 7): >= 1,000,000 encode+decode per second.
//
//   build/tests/bench/bench_codec --benchmark_filter=Telemetry
//
// items_per_second is frames per second. The C benchmarks are what the firmware and the
// Decoder run; the Wire ones add the SI conversion and std::variant of ground::wire.
#include <benchmark/benchmark.h>

#include <array>
#include <cstring>
#include <vector>

#include "ground/wire.hpp"
#include "robotlink/frame.h"
#include "robotlink/messages.h"

namespace {

// A realistic telemetry sample whose fields change with i (so nothing is constant-folded
// and COBS sees varying zero positions).
rl_msg telemetry(uint32_t i) {
  rl_msg m{};
  m.type = RL_MSG_TELEMETRY;
  rl_telemetry& t = m.u.telemetry;
  t.robot_time_ms = 1000u + 20u * i;
  t.traj_time_ms = static_cast<int32_t>(20u * i) - 100;
  t.x = static_cast<int32_t>(5000 + (i % 1000));
  t.y = -static_cast<int32_t>(3000 + (i % 777));
  t.theta = static_cast<int16_t>(i % 31416);
  t.v = 2500;
  t.omega = static_cast<int16_t>(500 - static_cast<int>(i % 1000));
  t.enc_left = static_cast<int32_t>(i * 3);
  t.enc_right = static_cast<int32_t>(i * 3 + 1);
  t.wheel_rate_left = 833;
  t.wheel_rate_right = 834;
  t.ins_yaw = t.theta;
  t.ins_yaw_rate = t.omega;
  t.ins_ax = 12;
  t.ins_ay = -300;
  t.volts_left = 6000;
  t.volts_right = 6100;
  t.err_x = static_cast<int16_t>(i % 50);
  t.err_y = -3;
  t.next_index = i + 25;
  t.free_slots = 7;
  t.state = RL_ST_RUNNING;
  t.flags = 0x0183;
  return m;
}

constexpr uint32_t kSamples = 1024;  // distinct messages cycled through

void BM_TelemetryEncodeDecode_C(benchmark::State& state) {
  std::vector<rl_msg> msgs;
  for (uint32_t i = 0; i < kSamples; ++i) msgs.push_back(telemetry(i));
  rl_decoder dec;
  rl_decoder_init(&dec);
  std::array<uint8_t, RL_MAX_FRAME> buf{};
  uint32_t i = 0;
  uint64_t ok = 0;
  for (auto _ : state) {
    const rl_msg& m = msgs[i++ % kSamples];
    const size_t n = rl_msg_encode(&m, static_cast<uint16_t>(i), buf.data(), buf.size());
    rl_frame f;
    int got = 0;
    rl_decoder_feed(&dec, buf.data(), n, &f, &got);
    rl_msg out;
    ok += (got && rl_msg_unpack(f.type, f.payload, f.payload_len, &out) == RL_OK) ? 1 : 0;
    benchmark::DoNotOptimize(out);
  }
  if (ok != static_cast<uint64_t>(state.iterations())) state.SkipWithError("frame lost");
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(state.iterations() * 66);
}
BENCHMARK(BM_TelemetryEncodeDecode_C);

void BM_TelemetryEncode_C(benchmark::State& state) {
  std::vector<rl_msg> msgs;
  for (uint32_t i = 0; i < kSamples; ++i) msgs.push_back(telemetry(i));
  std::array<uint8_t, RL_MAX_FRAME> buf{};
  uint32_t i = 0;
  for (auto _ : state) {
    const size_t n = rl_msg_encode(&msgs[i++ % kSamples], 1, buf.data(), buf.size());
    benchmark::DoNotOptimize(n);
    benchmark::DoNotOptimize(buf);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TelemetryEncode_C);

void BM_TelemetryDecode_C(benchmark::State& state) {
  // A stream of kSamples pre-encoded frames, decoded frame by frame.
  std::vector<uint8_t> stream;
  std::vector<size_t> ends;
  for (uint32_t i = 0; i < kSamples; ++i) {
    std::array<uint8_t, RL_MAX_FRAME> buf{};
    const rl_msg m = telemetry(i);
    const size_t n = rl_msg_encode(&m, static_cast<uint16_t>(i), buf.data(), buf.size());
    stream.insert(stream.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    ends.push_back(stream.size());
  }
  rl_decoder dec;
  rl_decoder_init(&dec);
  size_t pos = 0;
  uint32_t k = 0;
  for (auto _ : state) {
    if (k == kSamples) {
      k = 0;
      pos = 0;
    }
    rl_frame f;
    int got = 0;
    pos += rl_decoder_feed(&dec, stream.data() + pos, ends[k++] - pos, &f, &got);
    rl_msg out;
    benchmark::DoNotOptimize(rl_msg_unpack(f.type, f.payload, f.payload_len, &out));
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TelemetryDecode_C);

void BM_TelemetryEncodeDecode_Wire(benchmark::State& state) {
  std::vector<ground::wire::Message> msgs;
  for (uint32_t i = 0; i < kSamples; ++i)
    msgs.emplace_back(ground::wire::from_wire(telemetry(i).u.telemetry));
  ground::wire::Decoder dec;
  std::vector<uint8_t> buf;
  buf.reserve(RL_MAX_FRAME);
  uint32_t i = 0;
  uint64_t got = 0;
  for (auto _ : state) {
    buf.clear();
    ground::wire::encode(msgs[i % kSamples], static_cast<uint16_t>(i), buf);
    ++i;
    dec.feed(buf, [&](const ground::wire::Frame& f) {
      benchmark::DoNotOptimize(&f);
      ++got;
    });
  }
  if (got != static_cast<uint64_t>(state.iterations())) state.SkipWithError("frame lost");
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TelemetryEncodeDecode_Wire);

}  // namespace
