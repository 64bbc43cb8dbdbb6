// Reproducible random numbers for the simulator.
//
// xoshiro256++ (Blackman and Vigna, "Scrambled linear pseudorandom number generators", 2021),
// seeded through splitmix64, and normal deviates by Marsaglia's polar method. Both are written
// out here rather than taken from <random>, whose distributions differ between standard
// libraries: one seed gives the same numbers with any compiler and any thread count. Each noise
// source draws from its own stream (seed, stream id), so switching one source off leaves the
// others' realisations unchanged.
#pragma once

#include <cmath>
#include <cstdint>

namespace gyrocal {

// The registry of stream ids: every source of random numbers in the library draws from its own.
// The values are part of the results (changing one changes that source's numbers for a seed).
enum class Stream : std::uint64_t {
  user = 0,              // tests and benchmarks
  sim_white = 1,         // the simulator's white rate noise
  sim_band = 2,          // its blind-zone onset band
  sim_flicker = 3,       // its bias instability
  sim_walk = 4,          // its rate random walk
  sim_table = 5,         // the rate table's rate noise
  sim_accel = 6,         // the accelerometer's white noise
  sim_hand = 7,          // a hand-held session's poses, rates and wobble
  nn_init = 101,         // the network's initial weights (Nguyen-Widrow)
  nn_division = 202,     // the division of samples into training, validation and test
  export_vectors = 303,  // the test inputs of an exported model
  handheld_tilt = 404,   // a Ferraris fit's draws of its poses' tilt, for K's standard errors
  bootstrap = 0xb0075,   // compare's bootstrap resamples
};

class Rng {
 public:
  Rng(std::uint64_t seed, Stream stream);

  std::uint64_t next_u64() {
    const std::uint64_t result = rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  // Standard normal deviate.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double k = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * k;
    has_spare_ = true;
    return u * k;
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
  double spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace gyrocal
