// The ground session against the emulated robot (the real firmware on the simulated plant)
// in virtual time: whole runs, their metrics, and what the link impairments do.
#include <gtest/gtest.h>

#include "emu_fixture.hpp"

using ground::test::EmuRun;
using namespace ground;

TEST(InProcess, CircleNominalH2Completes) {
  EmuRun r("nominal");
  const auto res = r.go();
  EXPECT_EQ(r.session->outcome(), Outcome::kCompleted) << r.session->outcome_text();
  // A 0.5 m circle at 0.2 m/s with ramps: about 17.6 s of reference.
  EXPECT_GT(res.virtual_s, r.cfg.trajectory->duration());
  EXPECT_LT(res.virtual_s, r.cfg.trajectory->duration() + 3.0);
  EXPECT_GT(r.truth_after_settle.count(), 1000u);
  EXPECT_LT(r.truth_after_settle.rms(), 0.002) << "true RMS error " << r.truth_after_settle.rms();
  const LinkStats& l = r.session->link();
  EXPECT_EQ(l.decoder.crc_errors, 0u);
  EXPECT_EQ(l.rx_seq_gaps, 0u);
  EXPECT_EQ(l.samples_resent, 0u);
  EXPECT_GT(l.rtt_ms.size(), 10u);
  std::printf("circle nominal: true rms %.3f mm max %.3f mm, %.1f s virtual in %.1f ms (%.0fx)\n",
              r.truth_after_settle.rms() * 1e3, r.truth_after_settle.max() * 1e3, res.virtual_s,
              res.wall_s * 1e3, res.speedup());
}
