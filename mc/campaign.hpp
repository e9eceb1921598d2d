// Monte Carlo campaign files (TOML, toml++) and the per-run draw.
//
// A campaign file:
//   [campaign]
//   name = "fig6-truth-10pct"          # text
//   runs = 1000                        # >= 1
//   seed = 42                          # master seed, whole number in [0, 2^53]
//   from_deg = -82.82                  # initial equilibrium (the tether starts at rest there)
//   to_deg = -14.08                    # target (controller.target_deg)
//   wn_rad_s = 1.7e-4                  # optional: controller.wn_rad_s, zeta: controller.zeta
//   hours = 25                         # duration of each run
//   settle_tol_deg = 0.1               # a run is ok when |final error| <= this ...
//   max_settle_h = 25                  # ... and settle_time_h <= this (default: hours)
//   criteria = ["ok_fraction >= 0.99", "settle_time_h.p99 <= 20"]
//   [params.<section>]                 # fixed parameters, as in a config file (common/config.hpp)
//   [params.controller] law = 1        # the law is a parameter: 1 = minimum-time plan, 0 = Eq. 13
//                                      #   (default); another value or a name is one line, exit 2
//   [initial]  theta_sigma_deg = 0.5   # initial angle dispersion (normal, 1-sigma)
//              rate_deg_s = 0.0        # initial rate (mean, deg/s, |.| <= 0.1; default 0: at rest)
//              rate_sigma_deg_s = 1e-3 # initial rate dispersion (normal, 1-sigma, <= 0.1 deg/s)
//   [[dispersion]]                     # any parameter of the table, truth (orbit/tether/field,
//   key = "tether.length_m"            #   sensor, actuator, ...) or the controller's model.*
//   dist = "normal"                    # normal | uniform | truncated_normal
//   rel_sigma = 0.10                   # sigma as a fraction of the nominal, or sigma = (unit)
//   mean = 5000                        # optional, default the nominal (after [params])
//   lo = 4000  hi = 6000               # uniform / truncated_normal bounds (rel_lo/rel_hi:
//                                      #   fractions of the nominal, e.g. rel_lo = -0.1)
//   [[correlation]]                    # a correlated pair of two normal dispersions:
//   keys = ["tether.length_m", "tether.resistivity_ohm_m"]   # each key in one pair at most
//   rho = 0.6                          #   correlation in (-1, 1); 2x2 Cholesky factor
//                                      #   z_b' = rho z_a + sqrt(1 - rho^2) z_b of the two keys'
//                                      #   own standard normals (so z_a and every other
//                                      #   dispersion keep their values)
//   [[fault]]                          # each run gets this fault with `probability`, at a time
//   kind = "sensor.stuck_hold"         #   uniform in [t_min_h, t_max_h] (whole control steps)
//   value = 0.0                        # sensor.<plant SensorFault name> (stuck_at, stuck_hold,
//   duration_s = 600                   #   bias_step, noise_burst, nan, out_of_range, dropout)
//   probability = 0.5                  #   or actuator.stuck_at / actuator.stuck_open
//   t_min_h = 1  t_max_h = 10
// Sensor noise and bias, actuator quantization and slew are parameters (sensor.*, actuator.*)
// set in [params] or dispersed. sensor.seed is drawn per run (slot kSeedSlot) and may not be
// dispersed.
//
// Contract: parse_campaign fills `c` or returns false with ONE line in err naming the file and
// the key: unknown keys or sections, wrong types, an unknown parameter, a distribution that can
// leave the parameter's range (uniform/truncated bounds outside [min, max]; a normal whose mean
// +- 6 sigma leaves it: use truncated_normal), non-positive sigma, unknown fault kinds,
// probabilities outside [0, 1], malformed criteria, and an invalid nominal parameter set.
// draw_run is pure: (campaign, index) -> the dispersed parameters, initial angle and faults,
// from Stream(seed, index, slot) (mc/rng.hpp); it never depends on other runs.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/params.hpp"
#include "plant/plant.hpp"

namespace tether::mc {

enum class Dist : uint8_t { Normal, Uniform, TruncatedNormal };
const char* to_string(Dist d);

struct Dispersion {
  std::string key;
  Dist dist = Dist::Normal;
  double mean = 0.0, sigma = 0.0;  // normal, truncated normal
  double lo = 0.0, hi = 0.0;       // uniform, truncated normal
};

struct Correlation {
  size_t a = 0, b = 0;  // indices into Campaign::dispersions (both Dist::Normal)
  double rho = 0.0;
};

struct FaultSpec {
  std::string kind;  // "sensor.stuck_hold", "actuator.stuck_open", ...
  bool sensor = true;
  plant::SensorFault sensor_kind = plant::SensorFault::None;
  plant::ActuatorFault actuator_kind = plant::ActuatorFault::None;
  double value = 0.0, duration_s = 0.0, probability = 1.0, t_min_s = 0.0, t_max_s = 0.0;
};

enum class CmpOp : uint8_t { Ge, Le, Gt, Lt };
struct Criterion {
  std::string text;    // as written
  std::string metric;  // "ok_fraction", "settle_time_h.p99", ...
  CmpOp op = CmpOp::Ge;
  double value = 0.0;
};

struct Campaign {
  std::string name;
  std::string path;         // as given on the command line
  uint64_t digest = 0;      // FNV-1a 64 of the file's bytes
  uint64_t runs = 0;
  uint64_t seed = 0;
  double from_rad = 0.0;
  double duration_s = 0.0;
  double settle_tol_rad = 0.0;
  double max_settle_s = 0.0;
  double theta_sigma_rad = 0.0;
  double rate_mean_rad_s = 0.0, rate_sigma_rad_s = 0.0;
  Params nominal{};  // defaults, [params], target and gains
  std::vector<Dispersion> dispersions;
  std::vector<FaultSpec> faults;
  std::vector<Criterion> criteria;
  std::vector<Correlation> correlations;
};

// The metrics a criterion may name (besides ok_fraction, ok_fraction_lo, ok_fraction_hi, ok, runs)
// each with .p50 .p90 .p99 .max .min.
inline constexpr std::string_view kMetrics[] = {"settle_time_h", "final_error_deg",
                                                "min_res_u_ohm", "max_res_u_ohm", "saturated_s",
                                                "safe_s"};
bool known_metric(std::string_view metric);

bool parse_campaign(std::string_view text, std::string_view source, Campaign& c, std::string& err);
bool load_campaign(const std::string& path, Campaign& c, std::string& err);

inline constexpr uint32_t kSeedSlot = 0xFFFF0000u;
inline constexpr uint32_t kInitialSlot = 0xFFFF0001u;
inline constexpr uint32_t kFaultSlotBase = 0xFFFE0000u;
inline constexpr uint32_t kInitialRateSlot = 0xFFFF0002u;

struct InjectedFault {
  const FaultSpec* spec = nullptr;
  double t_s = 0.0;
};

struct RunSetup {
  uint64_t index = 0;
  uint64_t seed = 0;  // the run's own seed (sensor.seed = seed % 4e9)
  Params p{};
  double from_deg = 0.0;
  double from_rad = 0.0;  // deg_to_rad(from_deg)
  double from_rate_deg_s = 0.0;
  double from_rate_rad_s = 0.0;  // deg_to_rad(from_rate_deg_s)
  std::vector<double> values;  // dispersed value per Campaign::dispersions entry
  std::vector<InjectedFault> faults;
};
RunSetup draw_run(const Campaign& c, uint64_t index);

uint64_t fnv1a64(std::string_view bytes);

}  // namespace tether::mc
