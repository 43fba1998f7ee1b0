// Small statistics helpers shared by the session, the replay and the benchmarks.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace ground {

// Count, RMS and maximum of a stream of non-negative magnitudes.
class RunningStats {
 public:
  void add(double x) {
    ++n_;
    sum_sq_ += x * x;
    if (x > max_) max_ = x;
  }
  std::uint64_t count() const { return n_; }
  double rms() const { return n_ ? std::sqrt(sum_sq_ / static_cast<double>(n_)) : 0.0; }
  double max() const { return max_; }

 private:
  std::uint64_t n_ = 0;
  double sum_sq_ = 0;
  double max_ = 0;
};

// The p-th percentile (0..100) by linear interpolation between order statistics; 0 if empty.
double percentile(std::vector<double> values, double p);

}  // namespace ground
