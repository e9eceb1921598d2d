#include "mc/app.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <ostream>
#include <set>
#include <sstream>
#include <thread>

#include "common/cli_error.hpp"
#include "common/config.hpp"
#include "common/json.hpp"
#include "common/physics.hpp"
#include "common/round_trip.hpp"
#include "mc/campaign.hpp"
#include "mc/plot.hpp"
#include "mc/plot_script.hpp"
#include "mc/run.hpp"
#include "mc/summary.hpp"

extern char** environ;

namespace tether::mc {

namespace {

constexpr const char* kProg = "tether-mc";
namespace fs = std::filesystem;

struct Fail {
  int code;
  std::string msg;
};

bool parse_u64(std::string_view s, uint64_t& v) {
  if (s.empty() || s.size() > 18) return false;
  v = 0;
  for (const char ch : s) {
    if (ch < '0' || ch > '9') return false;
    v = v * 10 + static_cast<uint64_t>(ch - '0');
  }
  return true;
}

bool write_text(const fs::path& p, const std::string& text, std::string& err) {
  std::FILE* f = std::fopen(p.c_str(), "w");
  if (f == nullptr) {
    err = p.string() + ": cannot write";
    return false;
  }
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    err = p.string() + ": write failed";
    return false;
  }
  return true;
}

class Progress {
 public:
  Progress(uint64_t total, bool quiet)
      : total_(total), tty_(!quiet && ::isatty(STDERR_FILENO) == 1), quiet_(quiet),
        t0_(std::chrono::steady_clock::now()) {}
  void show(uint64_t done, uint64_t failed, bool last) {
    if (quiet_ || total_ == 0) return;
    const double el =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    const double rate = el > 0 ? static_cast<double>(done) / el : 0.0;
    const double eta = rate > 0 ? static_cast<double>(total_ - done) / rate : 0.0;
    if (tty_) {
      std::fprintf(stderr, "\rtether-mc: %llu/%llu runs  %.1f runs/s  ETA %.0f s  failures %llu   %s",
                   static_cast<unsigned long long>(done), static_cast<unsigned long long>(total_),
                   rate, eta, static_cast<unsigned long long>(failed), last ? "\n" : "");
    } else {
      const uint64_t decile = done * 10 / total_;
      if (decile <= last_decile_ && !last) return;
      if (last && done * 10 / total_ == last_decile_ && last_decile_ == 10) return;
      last_decile_ = decile;
      std::fprintf(stderr, "tether-mc: %llu/%llu runs, %.1f runs/s, %llu failed\n",
                   static_cast<unsigned long long>(done), static_cast<unsigned long long>(total_),
                   rate, static_cast<unsigned long long>(failed));
    }
    std::fflush(stderr);
  }

 private:
  uint64_t total_;
  bool tty_, quiet_;
  std::chrono::steady_clock::time_point t0_;
  uint64_t last_decile_ = 0;
};

}  // namespace

std::vector<RunResult> run_all(const Campaign& c, const std::vector<uint64_t>& idx,
                               unsigned threads, bool quiet) {
  return run_all(c, idx, threads, quiet, nullptr, {});
}

std::vector<RunResult> run_all(const Campaign& c, const std::vector<uint64_t>& idx,
                               unsigned threads, bool quiet, const std::atomic<int>* stop,
                               const std::function<void(const RunResult&)>& on_done) {
  std::vector<RunResult> res(idx.size());
  std::vector<std::atomic<bool>> finished(idx.size());
  std::atomic<size_t> next{0}, done{0}, failed{0};
  auto stopped = [&] { return stop != nullptr && stop->load() != 0; };
  auto work = [&] {
    for (;;) {
      if (stopped()) return;
      const size_t i = next.fetch_add(1);
      if (i >= idx.size()) return;
      res[i] = run_offline(c, draw_run(c, idx[i]));
      if (!res[i].ok) failed.fetch_add(1);
      finished[i].store(true, std::memory_order_release);
      done.fetch_add(1);
    }
  };
  std::vector<std::thread> pool;
  const unsigned n = std::max(1u, std::min<unsigned>(threads, static_cast<unsigned>(idx.size())));
  for (unsigned t = 0; t < n; ++t) pool.emplace_back(work);
  Progress pr(idx.size(), quiet);
  size_t emitted = 0;
  auto emit_prefix = [&] {
    while (emitted < idx.size() && finished[emitted].load(std::memory_order_acquire)) {
      if (on_done) on_done(res[emitted]);
      ++emitted;
    }
  };
  for (int tick = 1; done.load() < idx.size() && !stopped(); ++tick) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    emit_prefix();
    if (tick % 40 == 0) pr.show(done.load(), failed.load(), false);
  }
  for (auto& t : pool) t.join();
  emit_prefix();
  if (done.load() == idx.size()) {
    pr.show(done.load(), failed.load(), true);
    return res;
  }
  std::vector<RunResult> part;
  for (size_t i = 0; i < idx.size(); ++i) {
    if (!finished[i].load()) continue;
    if (i > emitted && on_done) on_done(res[i]);
    part.push_back(std::move(res[i]));
  }
  return part;
}

int spawn_child(const std::vector<std::string>& argv, const std::string& log_path) {
  if (argv.empty()) return -1;
  std::vector<char*> a;
  for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
  a.push_back(nullptr);
  int status_pipe[2];  // closed by a successful exec; an error number otherwise
  if (::pipe2(status_pipe, O_CLOEXEC) != 0) return -1;
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {
    // The child: async-signal-safe calls only (the parent may have threads).
    if (::prctl(PR_SET_PDEATHSIG, SIGTERM) != 0 || ::getppid() != parent) ::_exit(127);
    const int out = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    const int in = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    if (out >= 0 && in >= 0 && ::dup2(out, STDOUT_FILENO) >= 0 && ::dup2(out, STDERR_FILENO) >= 0 &&
        ::dup2(in, STDIN_FILENO) >= 0)
      ::execve(a[0], a.data(), environ);
    const int err = errno;
    [[maybe_unused]] const ssize_t w = ::write(status_pipe[1], &err, sizeof err);
    ::_exit(127);
  }
  ::close(status_pipe[1]);
  if (pid < 0) {
    ::close(status_pipe[0]);
    return -1;
  }
  int err = 0;
  ssize_t n;
  do {
    n = ::read(status_pipe[0], &err, sizeof err);
  } while (n < 0 && errno == EINTR);
  ::close(status_pipe[0]);
  if (n > 0) {  // the exec failed: the child is gone
    int st = 0;
    ::waitpid(pid, &st, 0);
    return -1;
  }
  return static_cast<int>(pid);
}

namespace {

// ----- rig runs: tether-plant + tether-fw in lockstep over a private unix bus -----------
std::string params_toml(const Params& p) {
  std::map<std::string, std::vector<std::pair<std::string, double>>> secs;
  std::vector<std::string> order;
  for (const ParamSpec& s : param_table()) {
    const std::string key(s.key);
    const auto dot = key.find('.');
    const std::string sec = key.substr(0, dot);
    if (secs.find(sec) == secs.end()) order.push_back(sec);
    secs[sec].emplace_back(key.substr(dot + 1), s.get(p));
  }
  std::string t;
  for (const std::string& sec : order) {
    t += "[" + sec + "]\n";
    for (const auto& [k, v] : secs[sec]) {
      std::string num = round_trip_text(v);
      if (num.find_first_of(".eE") == std::string::npos && find_param(sec + "." + k)->kind == ParamKind::Real)
        num += ".0";
      t += k + " = " + num + "\n";
    }
  }
  return t;
}

std::string program_path(const char* env, const char* rel) {
  if (const char* e = std::getenv(env); e != nullptr && *e != '\0') return e;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return (self.parent_path() / ".." / rel).lexically_normal().string();
}

pid_t spawn(const std::vector<std::string>& argv, const std::string& log) { return spawn_child(argv, log); }

// Waits for pid up to deadline; kills it (SIGKILL) after. Returns the exit status or -1.
int wait_until(pid_t pid, std::chrono::steady_clock::time_point deadline) {
  for (;;) {
    int st = 0;
    const pid_t r = ::waitpid(pid, &st, WNOHANG);
    if (r == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    if (r < 0) return -1;
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &st, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

struct RigOutcome {
  bool ran = false;
  double final_theta_deg = 0.0;
  std::string error;
};

RigOutcome run_on_rig(const Campaign& c, const RunSetup& s, const fs::path& dir) {
  RigOutcome o;
  std::error_code ec;
  fs::create_directories(dir, ec);
  std::string err;
  const fs::path cfg = dir / "params.toml";
  if (!write_text(cfg, params_toml(s.p), err)) {
    o.error = err;
    return o;
  }
  const std::string plant = program_path("TETHER_PLANT", "plant/tether-plant");
  const std::string fwp = program_path("TETHER_FW", "firmware/tether-fw");
  const std::string from = round_trip_text(s.from_deg), dur = round_trip_text(c.duration_s);
  const std::string bus = "unix:mc" + std::to_string(::getpid()) + "-" + std::to_string(s.index);
  std::vector<std::string> pargs{plant, "--bus", bus, "--lockstep", "--from", from, "--duration-s", dur,
                                 "--config", cfg.string(), "--json-summary", (dir / "plant.json").string(),
                                 "--log-level", "warn"};
  for (std::string& a : rig_plant_args(s)) pargs.push_back(std::move(a));
  const pid_t pp = spawn(pargs, (dir / "plant.log").string());
  if (pp < 0) {
    o.error = "cannot start " + plant;
    return o;
  }
  const pid_t fp = spawn({fwp, "--bus", bus, "--lockstep", "--mode", "maneuver", "--duration-s", dur,
                          "--config", cfg.string(), "--json-summary", (dir / "fw.json").string(),
                          "--log-level", "warn"},
                         (dir / "fw.log").string());
  if (fp < 0) {
    ::kill(pp, SIGINT);
    wait_until(pp, std::chrono::steady_clock::now() + std::chrono::seconds(10));
    o.error = "cannot start " + fwp;
    return o;
  }
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::seconds(60 + static_cast<long>(c.duration_s / 500.0));
  const int frc = wait_until(fp, deadline);
  const int prc = wait_until(pp, std::chrono::steady_clock::now() + std::chrono::seconds(10));
  if (frc != 0 || prc != 0) {
    o.error = "rig run " + std::to_string(s.index) + ": tether-fw exit " + std::to_string(frc) +
              ", tether-plant exit " + std::to_string(prc) + " (logs in " + dir.string() + ")";
    return o;
  }
  try {
    std::ifstream f(dir / "plant.json");
    const Json j = Json::parse(f);
    o.final_theta_deg = j.at("final_theta_deg").get<double>();
    o.ran = true;
  } catch (const std::exception& e) {
    o.error = (dir / "plant.json").string() + ": " + e.what();
  }
  return o;
}

// ----- SIGINT / SIGTERM during a run ---------------------------------------------------------
std::atomic<int> g_stop_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

extern "C" void on_stop_signal(int sig) { g_stop_signal.store(sig); }

// Installs the stop handler (one-shot: a second signal takes the default action) for its
// lifetime and restores the previous handlers after.
class StopSignals {
 public:
  StopSignals() {
    g_stop_signal.store(0);
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = static_cast<int>(SA_RESETHAND);  // 0x80000000u in glibc
    ::sigaction(SIGINT, &sa, &old_int_);
    ::sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopSignals() {
    ::sigaction(SIGINT, &old_int_, nullptr);
    ::sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {}, old_term_ {};
};

// ----- output ------------------------------------------------------------------------------
bool write_outputs(const Campaign& c, const std::vector<RunResult>& runs, const Json& meta,
                   const fs::path& out, const Json& summary, bool complete, std::string& err) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    err = out.string() + ": cannot create the output folder: " + ec.message();
    return false;
  }
  std::string lines;
  for (const RunResult& r : runs) lines += json_line(run_json(c, r)) + "\n";
  if (!write_text(out / "runs.jsonl", lines, err)) return false;
  if (!write_json_file((out / "meta.json").string(), meta, err)) return false;
  if (!write_json_file((out / "summary.json").string(), summary, err)) return false;
  if (complete && !write_text(out / "junit.xml", junit_xml(c, summary), err)) return false;
  return true;
}

std::string hex64(uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

int finish(const Json& summary, std::ostream& out) {
  out << json_line(summary) << std::endl;
  if (!summary_passed(summary)) {
    for (const Json& e : summary["criteria"]) {
      if (!e["pass"].get<bool>())
        std::fprintf(stderr, "tether-mc: criterion failed: %s (value %s)\n",
                     e["criterion"].get<std::string>().c_str(), json_line(e["value"]).c_str());
    }
    return kExitCriterionFailed;
  }
  return cli::kExitOk;
}

struct RunOpts {
  std::string campaign, out, shard;
  std::optional<uint64_t> runs, only;
  unsigned threads = 0;
  uint64_t rig = 0;
  bool quiet = false;
  bool shard_given = false;
};

int cmd_run(const RunOpts& o, std::ostream& out) {
  Campaign c;
  std::string err;
  if (!load_campaign(o.campaign, c, err)) return cli::usage_error(kProg, err);
  if (o.runs) {
    if (*o.runs < 1 || *o.runs > 100'000'000) return cli::usage_error(kProg, "--runs must be in [1, 1e8]");
    c.runs = *o.runs;
  }
  uint64_t si = 0, sn = 1;
  if (o.shard_given) {
    const auto slash = o.shard.find('/');
    if (slash == std::string::npos || !parse_u64(o.shard.substr(0, slash), si) ||
        !parse_u64(o.shard.substr(slash + 1), sn) || sn == 0 || si >= sn)
      return cli::usage_error(kProg, "--shard " + o.shard + ": expected I/N with 0 <= I < N");
    if (sn > c.runs)
      return cli::usage_error(kProg, "--shard " + o.shard + ": more shards than runs (" +
                                         std::to_string(c.runs) + ")");
  }
  if (o.only && *o.only >= c.runs)
    return cli::usage_error(kProg, "--only " + std::to_string(*o.only) + ": the campaign has runs 0.." +
                                       std::to_string(c.runs - 1));
  if (o.only && o.shard_given) return cli::usage_error(kProg, "--only and --shard exclude each other");
  if (std::string why; o.rig > 0 && !rig_capable(c, &why)) return cli::usage_error(kProg, "--rig: " + why);
  std::vector<uint64_t> idx;
  if (o.only) idx.push_back(*o.only);
  else
    for (uint64_t i = si; i < c.runs; i += sn) idx.push_back(i);
  const unsigned threads = o.threads > 0 ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  const fs::path outdir(o.out);
  {
    std::error_code ec;
    fs::create_directories(outdir, ec);
    if (ec) {
      cli::print_error(kProg, outdir.string() + ": cannot create the output folder: " + ec.message());
      return cli::kExitIo;
    }
  }
  std::FILE* lines = std::fopen((outdir / "runs.jsonl").c_str(), "w");
  if (lines == nullptr) {
    cli::print_error(kProg, (outdir / "runs.jsonl").string() + ": cannot write");
    return cli::kExitIo;
  }
  std::vector<RunResult> runs;
  {
    const StopSignals guard;
    runs = run_all(c, idx, threads, o.quiet, &g_stop_signal, [&](const RunResult& r) {
      const std::string l = json_line(run_json(c, r)) + "\n";
      std::fwrite(l.data(), 1, l.size(), lines);
      std::fflush(lines);
    });
  }
  std::fclose(lines);
  if (const int sig = g_stop_signal.load(); sig != 0) {
    Json meta{{"campaign_file", c.path},  {"campaign_digest", hex64(c.digest)}, {"runs", c.runs},
              {"shard", o.shard_given ? Json(o.shard) : Json(nullptr)},
              {"only", o.only ? Json(*o.only) : Json(nullptr)}, {"indices", idx.size()},
              {"interrupted", true}};
    Json summary = summarize(c, runs, false);
    summary["interrupted"] = true;
    if (!write_outputs(c, runs, meta, outdir, summary, false, err)) {
      cli::print_error(kProg, err);
      return cli::kExitIo;
    }
    std::fprintf(stderr, "tether-mc: interrupted by signal %d after %zu of %zu runs; partial results in %s\n",
                 sig, runs.size(), idx.size(), outdir.c_str());
    out << json_line(summary) << std::endl;
    return 128 + sig;
  }
  Json rig = Json::array();
  bool rig_failed = false;
  for (uint64_t i = 0; i < o.rig && i < runs.size(); ++i) {
    const RunSetup s = draw_run(c, runs[i].index);
    const RigOutcome ro = run_on_rig(c, s, outdir / ("rig-" + std::to_string(s.index)));
    Json e{{"index", s.index}};
    if (!ro.ran) {
      e["error"] = ro.error;
      rig_failed = true;
      std::fprintf(stderr, "tether-mc: %s\n", cli::one_line(ro.error).c_str());
    } else {
      const double d = std::abs(rad_to_deg(wrap_angle_rad(deg_to_rad(ro.final_theta_deg) -
                                                          deg_to_rad(runs[i].final_theta_deg))));
      e["offline_final_theta_deg"] = runs[i].final_theta_deg;
      e["rig_final_theta_deg"] = rad_to_deg(wrap_angle_rad(deg_to_rad(ro.final_theta_deg)));
      e["difference_deg"] = d;
      e["match"] = d <= 1e-9;
      if (d > 1e-9) {
        rig_failed = true;
        runs[i].ok = false;
        runs[i].reason = "the rig's final angle differs from the offline run's by more than 1e-9 deg";
      }
    }
    rig.push_back(e);
  }
  const bool complete = idx.size() == c.runs;
  Json meta{{"campaign_file", c.path},  {"campaign_digest", hex64(c.digest)}, {"runs", c.runs},
            {"shard", o.shard_given ? Json(o.shard) : Json(nullptr)},
            {"only", o.only ? Json(*o.only) : Json(nullptr)}, {"indices", idx.size()}};
  Json summary = summarize(c, runs, complete);
  if (!rig.empty()) summary["rig"] = rig;
  if (!write_outputs(c, runs, meta, outdir, summary, complete, err)) {
    cli::print_error(kProg, err);
    return cli::kExitIo;
  }
  size_t shown = 0;
  for (const Json& w : summary["worst"]) {
    if (w["ok"].get<bool>() || shown++ == 5) break;
    std::string on_rig;
    if (w["rerun_rig"].is_string()) {
      on_rig = "; on the rig: " + w["rerun_rig"].get<std::string>();
      std::string plant_args;
      for (const std::string& a : rig_plant_args(draw_run(c, w["index"].get<uint64_t>())))
        plant_args += " " + a;
      if (!plant_args.empty()) on_rig += " (tether-plant gets" + plant_args + ")";
    }
    std::fprintf(stderr, "tether-mc: run %llu failed (%s); re-run: %s%s\n",
                 static_cast<unsigned long long>(w["index"].get<uint64_t>()),
                 w["reason"].get<std::string>().c_str(), w["rerun"].get<std::string>().c_str(),
                 on_rig.c_str());
  }
  const int rc = finish(summary, out);
  if (rig_failed) return cli::kExitIo;
  return rc;
}

int cmd_merge(const std::vector<std::string>& dirs, const std::string& outdir, std::ostream& out) {
  Campaign c;
  std::string err, digest;
  uint64_t runs_n = 0;
  std::vector<RunResult> all;
  std::vector<int> seen;
  for (size_t d = 0; d < dirs.size(); ++d) {
    const fs::path dir(dirs[d]);
    Json meta;
    try {
      std::ifstream f(dir / "meta.json");
      if (!f) return cli::usage_error(kProg, dirs[d] + ": no meta.json (not a tether-mc output folder)");
      meta = Json::parse(f);
      if (d == 0) {
        digest = meta.at("campaign_digest").get<std::string>();
        runs_n = meta.at("runs").get<uint64_t>();
        const std::string path = meta.at("campaign_file").get<std::string>();
        if (!load_campaign(path, c, err)) return cli::usage_error(kProg, err);
        if (hex64(c.digest) != digest)
          return cli::usage_error(kProg, path + ": the campaign file changed since " + dirs[d] + " was run");
        c.runs = runs_n;
        seen.assign(runs_n, 0);
      } else if (meta.at("campaign_digest").get<std::string>() != digest ||
                 meta.at("runs").get<uint64_t>() != runs_n) {
        return cli::usage_error(kProg, dirs[d] + ": another campaign (digest or runs differ from " + dirs[0] + ")");
      }
    } catch (const std::exception& e) {
      return cli::usage_error(kProg, dirs[d] + "/meta.json: " + e.what());
    }
    std::ifstream f(dir / "runs.jsonl");
    if (!f) return cli::usage_error(kProg, dirs[d] + ": no runs.jsonl");
    std::string line;
    size_t ln = 0;
    while (std::getline(f, line)) {
      ++ln;
      RunResult r;
      Json j;
      try {
        j = Json::parse(line);
      } catch (const std::exception& e) {
        return cli::usage_error(kProg, dirs[d] + "/runs.jsonl line " + std::to_string(ln) + ": not JSON");
      }
      if (!run_from_json(c, j, r, err))
        return cli::usage_error(kProg, dirs[d] + "/runs.jsonl line " + std::to_string(ln) + ": " + err);
      if (r.index >= runs_n)
        return cli::usage_error(kProg, dirs[d] + ": run " + std::to_string(r.index) + " is outside the campaign");
      if (++seen[r.index] > 1)
        return cli::usage_error(kProg, "run " + std::to_string(r.index) + " is present twice (" + dirs[d] + ")");
      all.push_back(std::move(r));
    }
  }
  std::vector<uint64_t> missing;
  for (uint64_t i = 0; i < runs_n; ++i)
    if (seen[i] == 0) missing.push_back(i);
  if (!missing.empty()) {
    std::string m = std::to_string(missing.size()) + " of " + std::to_string(runs_n) + " runs missing (first:";
    for (size_t i = 0; i < missing.size() && i < 5; ++i) m += " " + std::to_string(missing[i]);
    return cli::usage_error(kProg, m + ")");
  }
  std::sort(all.begin(), all.end(), [](const RunResult& a, const RunResult& b) { return a.index < b.index; });
  const Json summary = summarize(c, all, true);
  if (!outdir.empty()) {
    Json meta{{"campaign_file", c.path}, {"campaign_digest", digest}, {"runs", runs_n},
              {"shard", nullptr}, {"only", nullptr}, {"indices", runs_n}, {"merged_from", dirs}};
    if (!write_outputs(c, all, meta, fs::path(outdir), summary, true, err)) {
      cli::print_error(kProg, err);
      return cli::kExitIo;
    }
  }
  return finish(summary, out);
}

// ----- plot ---------------------------------------------------------------------------------
int cmd_plot(const std::string& dir_s, const std::string& out_s, uint64_t sample_n, std::ostream& out) {
  const fs::path dir(dir_s);
  Campaign c;
  std::string err;
  std::vector<RunResult> runs;
  try {
    std::ifstream f(dir / "meta.json");
    if (!f) return cli::usage_error(kProg, dir_s + ": no meta.json (not a tether-mc output folder)");
    const Json meta = Json::parse(f);
    const std::string path = meta.at("campaign_file").get<std::string>();
    if (!load_campaign(path, c, err)) return cli::usage_error(kProg, err);
    if (hex64(c.digest) != meta.at("campaign_digest").get<std::string>())
      return cli::usage_error(kProg, path + ": the campaign file changed since " + dir_s + " was run");
    c.runs = meta.at("runs").get<uint64_t>();
  } catch (const std::exception& e) {
    return cli::usage_error(kProg, dir_s + "/meta.json: " + e.what());
  }
  std::ifstream f(dir / "runs.jsonl");
  if (!f) return cli::usage_error(kProg, dir_s + ": no runs.jsonl");
  std::string line;
  for (size_t ln = 1; std::getline(f, line); ++ln) {
    RunResult r;
    Json j;
    try {
      j = Json::parse(line);
    } catch (const std::exception&) {
      return cli::usage_error(kProg, dir_s + "/runs.jsonl line " + std::to_string(ln) + ": not JSON");
    }
    if (!run_from_json(c, j, r, err))
      return cli::usage_error(kProg, dir_s + "/runs.jsonl line " + std::to_string(ln) + ": " + err);
    runs.push_back(std::move(r));
  }
  if (runs.empty()) return cli::usage_error(kProg, dir_s + "/runs.jsonl has no runs");
  const fs::path outdir = out_s.empty() ? dir / "plots" : fs::path(out_s);
  std::error_code ec;
  fs::create_directories(outdir, ec);
  if (ec) {
    cli::print_error(kProg, outdir.string() + ": cannot create the folder: " + ec.message());
    return cli::kExitIo;
  }
  std::string csv;
  if (!trace_csv(c, plot_selection(runs, 5, sample_n), runs, csv, err)) {
    cli::print_error(kProg, err);
    return cli::kExitIo;
  }
  if (!write_text(outdir / "traces.csv", csv, err)) {
    cli::print_error(kProg, err);
    return cli::kExitIo;
  }
  const char* py_env = std::getenv("PYTHON");
  const std::string py = py_env != nullptr && *py_env != '\0' ? py_env : "/usr/bin/python3";
  const std::string target = round_trip_text(c.nominal.controller.target_deg);
  const fs::path log = outdir / "plot.log";
  const pid_t pid = spawn({py, "-c", kPlotScript, dir.string(), outdir.string(), target}, log.string());
  if (pid < 0) {
    cli::print_error(kProg, py + ": cannot start (install python3-matplotlib: scripts/setup.sh)");
    return cli::kExitIo;
  }
  int st = 0;
  ::waitpid(pid, &st, 0);
  std::ifstream lf(log);
  std::stringstream ls;
  ls << lf.rdbuf();
  if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) {
    std::string tail = ls.str();
    while (!tail.empty() && tail.back() == '\n') tail.pop_back();
    const auto nl = tail.rfind('\n');
    cli::print_error(kProg, py + " failed making the plots (needs python3-matplotlib): " +
                                (nl == std::string::npos ? tail : tail.substr(nl + 1)) + " (" +
                                log.string() + ")");
    return cli::kExitIo;
  }
  for (const char* png : {"mc_settle_hist.png", "mc_theta_envelope.png"}) {
    if (!fs::exists(outdir / png) || fs::file_size(outdir / png, ec) == 0) {
      cli::print_error(kProg, (outdir / png).string() + ": not written");
      return cli::kExitIo;
    }
  }
  out << Json{{"plots", Json::array({(outdir / "mc_settle_hist.png").string(),
                                     (outdir / "mc_theta_envelope.png").string()})},
              {"traces", (outdir / "traces.csv").string()}}.dump()
      << std::endl;
  return cli::kExitOk;
}

}  // namespace

int mc_main(int argc, const char* const* argv, std::ostream& out) {
  CLI::App app{"tether-mc: Monte Carlo campaigns of the tether maneuvers (offline, rig, shards, Slurm)"};
  app.require_subcommand(1);
  RunOpts ro;
  CLI::App* run = app.add_subcommand("run", "run a campaign (or its shard / one run)");
  run->add_option("campaign", ro.campaign, "campaign TOML file")->required();
  run->add_option("--out", ro.out, "output folder")->required();
  std::string runs_s, only_s, threads_s, rig_s;
  CLI::Option* o_runs = run->add_option("--runs", runs_s, "number of runs (overrides the campaign's)");
  CLI::Option* o_shard = run->add_option("--shard", ro.shard, "I/N: only the runs with index % N == I");
  CLI::Option* o_only = run->add_option("--only", only_s, "only run K (re-run one case)");
  CLI::Option* o_threads = run->add_option("--threads", threads_s, "worker threads (default: every core)");
  CLI::Option* o_rig = run->add_option("--rig", rig_s, "run the first N runs again on the real rig (lockstep, unix bus)");
  run->add_flag("--quiet", ro.quiet, "no progress lines");
  std::vector<std::string> dirs;
  std::string merge_out;
  CLI::App* merge = app.add_subcommand("merge", "merge shard folders into the campaign's summary");
  merge->add_option("dirs", dirs, "shard output folders")->required();
  merge->add_option("--out", merge_out, "write the merged runs, summary and JUnit here");
  std::string plot_dir, plot_out, plot_sample_s;
  CLI::App* plot = app.add_subcommand("plot", "settle-time histogram and theta2 envelope (PNG) of a run folder");
  plot->add_option("dir", plot_dir, "tether-mc run (or merge --out) folder")->required();
  plot->add_option("--out", plot_out, "folder for the PNGs and traces.csv (default DIR/plots)");
  CLI::Option* o_sample = plot->add_option("--sample", plot_sample_s, "runs re-run for the envelope (default 40)");
  const int rc = cli::parse_or_exit_code(app, argc, argv, kProg);
  if (rc >= 0) return rc;
  if (run->parsed()) {
    uint64_t v = 0;
    auto num = [&](const std::string& s, const char* opt, uint64_t lo, uint64_t hi) -> std::optional<int> {
      if (!parse_u64(s, v) || v < lo || v > hi)
        return cli::usage_error(kProg, std::string(opt) + " " + s + ": expected a whole number in [" +
                                           std::to_string(lo) + ", " + std::to_string(hi) + "]");
      return std::nullopt;
    };
    if (o_shard->count() > 0) ro.shard_given = true;
    if (o_runs->count() > 0) {
      if (auto e = num(runs_s, "--runs", 1, 100'000'000)) return *e;
      ro.runs = v;
    }
    if (o_only->count() > 0) {
      if (auto e = num(only_s, "--only", 0, 100'000'000)) return *e;
      ro.only = v;
    }
    if (o_threads->count() > 0) {
      if (auto e = num(threads_s, "--threads", 1, 1024)) return *e;
      ro.threads = static_cast<unsigned>(v);
    }
    if (o_rig->count() > 0) {
      if (auto e = num(rig_s, "--rig", 0, 1000)) return *e;
      ro.rig = v;
    }
    return cmd_run(ro, out);
  }
  if (plot->parsed()) {
    uint64_t n = 40;
    if (o_sample->count() > 0 && (!parse_u64(plot_sample_s, n) || n < 2 || n > 10000))
      return cli::usage_error(kProg, "--sample " + plot_sample_s + ": expected a whole number in [2, 10000]");
    return cmd_plot(plot_dir, plot_out, n, out);
  }
  return cmd_merge(dirs, merge_out, out);
}

}  // namespace tether::mc
