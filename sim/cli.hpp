// tether-sim command line: the offline simulator of the paper (no CAN).
//
// Subcommands (every one takes --config FILE.toml, repeated --set section.key=value, --json):
//   equilibria --res-u OHM                       all roots of Eq. 11 with stability, Eq. 12
//   resistance --theta DEG                       inverse of Eq. 11 (Res_u making DEG an equilibrium)
//   natural [--from DEG] [--res-u OHM] [--days N] [--csv FILE]          Fig. 4
//   maneuver --from DEG [--to DEG] [--wn W] [--zeta Z] [--hours H] [--dt S] [--csv FILE]  Figs 5-7
//   phase [--res-u OHM] --csv FILE               Fig. 3 phase-portrait data
//   gains --from DEG --to DEG                    Eqs. 16-17 wn_max and a simulated check
//   params                                       the parameter table with effective values
// Truth and model (common/params.hpp): maneuver and gains integrate the truth plant (orbit.*,
// tether.*, field.*) under the control law computed from the controller's model (model.*), and
// report "model_mismatch": {truth_key: {"model": v, "truth": v}} for every differing pair ({}
// when none) plus one text line naming them; equilibria, resistance, natural and phase analyse the
// truth. natural takes --rtol and --integrator (bulirsch_stoer, the default, dopri5 or rkf78).
// The JSON keys are a contract for scripts; see run_cli's help text for all options. --json
// prints one object on one line (common/json.hpp); integer counts (steps, csv_rows,
// trajectories) are JSON integers, non-finite numbers null.
//
// Exit status (common/cli_error.hpp): kExitOk; kExitUsage for bad options, bad config files,
// unknown/invalid parameters and out-of-range values; kExitInfeasible for requests no system
// could satisfy (no equilibrium resistance for the angle, a resistance beyond the actuator's
// range, a maneuver to where it starts); kExitIo for I/O failures while writing and unexpected
// errors. Results go to standard output; every failure writes exactly ONE line
// "tether-sim: error: ..." to standard error (cli::print_error). Nothing escapes run_cli.
// Rig-only parameters (sensor.*, actuator quantization/slew/timeout, controller.period_s) that
// differ from their defaults are not modelled offline: a successful run then writes one line
// "tether-sim: note: ..." to standard error naming them, so they are never ignored silently.
#pragma once

namespace tether::sim {

int run_cli(int argc, const char* const* argv);

}  // namespace tether::sim
