// tether-mc: Monte Carlo campaigns of the rig's maneuvers (library side of the program).
//
//   tether-mc run CAMPAIGN.toml --out DIR [--runs N] [--shard I/N] [--only K] [--threads T]
//                 [--rig N] [--quiet]
//   tether-mc merge DIR... [--out DIR]
//   tether-mc plot DIR [--out FIGDIR] [--sample N]   (mc/plot.hpp; PNGs by python3-matplotlib)
//
// run: the runs of this invocation are the campaign's indices 0..runs-1, or those with
//   index % N == I (--shard I/N, 0 <= I < N), or only K (--only K). Each is run offline
//   (mc/run.hpp) on a pool of T threads (default: the hardware's); results are written in
//   index order, so the output never depends on T. DIR gets runs.jsonl (one line per run),
//   meta.json (campaign file, digest, runs, shard, indices), summary.json and, when every
//   index is present, junit.xml from the criteria. --rig N: the first N runs of the selection
//   are run again as real tether-plant and tether-fw processes in lockstep over a private unix
//   bus (programs next to this one: ../plant/tether-plant, ../firmware/tether-fw, or
//   $TETHER_PLANT / $TETHER_FW) and their final angle compared to the offline one
//   (|difference| <= 1e-9 deg, else the run fails with the reason). Each rig plant gets its
//   run's drawn faults and initial rate (summary.hpp rig_plant_args: tether-plant --fault,
//   --rate-deg-s); a campaign with a fault value the plant refuses, or whose initial-rate draws
//   can leave --rate-deg-s's [-1, 1] deg/s, is refused (rig_capable, with the reason).
// merge: reads DIR/meta.json and DIR/runs.jsonl of each shard; every shard must name the same
//   campaign (file digest and runs), and every index must be present exactly once; then
//   writes (with --out) and prints the summary a single run would, bit for bit.
// Both print the summary JSON as their last stdout line. A progress line (runs done, rate, ETA,
// failures) is redrawn on stderr when it is a terminal; otherwise one line per 10 % of runs.
// SIGINT/SIGTERM during run: no new runs start, the runs under way finish, and runs.jsonl
//   (written line by line as runs complete, in index order), meta.json and summary.json (with
//   "interrupted": true, the completed runs only, no criteria, no junit.xml) are written; exit
//   128 + the signal number. A second signal ends the process at once.
// Exit: 0 ok; 4 a criterion failed; 2 bad input (one line "tether-mc: error: ..."); 1 I/O or a
// rig run that could not complete.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "mc/campaign.hpp"
#include "mc/run.hpp"

namespace tether::mc {

// The runs `indices` of c on `threads` worker threads (each takes the next index; results in
// the order of `indices`, whatever the threads did). quiet: no progress lines on stderr.
std::vector<RunResult> run_all(const Campaign& c, const std::vector<uint64_t>& indices,
                               unsigned threads, bool quiet);
// The same, stoppable and streamed: when *stop becomes non-zero the workers take no new index
// (runs under way finish) and only the completed runs are returned (in the order of indices);
// on_done is called on the calling thread for each completed run in the order of indices, as
// soon as every run before it is done (after a stop: the completed runs past a gap as well).
std::vector<RunResult> run_all(const Campaign& c, const std::vector<uint64_t>& indices,
                               unsigned threads, bool quiet, const std::atomic<int>* stop,
                               const std::function<void(const RunResult&)>& on_done);

inline constexpr int kExitCriterionFailed = 4;

// Starts argv[0] (a path) with argv, stdout and stderr to log_path (created or truncated),
// stdin from /dev/null; returns its pid, or -1 when it could not be started. The child gets
// SIGTERM when the thread that called this ends, whatever ended it (PR_SET_PDEATHSIG; a child
// whose parent is already gone at its start exits at once), so a killed tether-mc, or a killed
// test running it, leaves no rig process behind. The caller waits for the child as before.
int spawn_child(const std::vector<std::string>& argv, const std::string& log_path);

int mc_main(int argc, const char* const* argv, std::ostream& out);

}  // namespace tether::mc
