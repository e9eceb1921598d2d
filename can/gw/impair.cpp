#include "can/gw/impair.hpp"

#include <algorithm>
#include <charconv>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "common/round_trip.hpp"

namespace tether::can::gw {

std::string_view kind_name(Kind k) {
  switch (k) {
    case Kind::Drop: return "drop";
    case Kind::Delay: return "delay";
    case Kind::Duplicate: return "dup";
    case Kind::Reorder: return "reorder";
    case Kind::Flip: return "flip";
  }
  return "?";
}

std::string_view dir_name(DirSel d) {
  switch (d) {
    case DirSel::Both: return "both";
    case DirSel::AtoB: return "ab";
    case DirSel::BtoA: return "ba";
  }
  return "?";
}

bool dir_selected(DirSel sel, Dir d) {
  return sel == DirSel::Both || (sel == DirSel::AtoB && d == Dir::AtoB) ||
         (sel == DirSel::BtoA && d == Dir::BtoA);
}

bool parse_dir(std::string_view s, DirSel& out) {
  if (s == "both") { out = DirSel::Both; return true; }
  if (s == "ab" || s == "a2b") { out = DirSel::AtoB; return true; }
  if (s == "ba" || s == "b2a") { out = DirSel::BtoA; return true; }
  return false;
}

namespace {

std::vector<std::string_view> split_ws(std::string_view s) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\n' || s[i] == '\r')) ++i;
    size_t j = i;
    while (j < s.size() && !(s[j] == ' ' || s[j] == '\t' || s[j] == '\n' || s[j] == '\r')) ++j;
    if (j > i) out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

// Decimal, or hexadecimal after 0x/0X; a leading 0 is decimal (never octal: "010" is ten).
bool to_u64(std::string_view s, uint64_t& v) {
  int base = 10;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    base = 16;
    s.remove_prefix(2);
  }
  if (s.empty() || s.size() > 20) return false;
  uint64_t x = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x, base);
  if (ec != std::errc() || end != s.data() + s.size()) return false;
  v = x;
  return true;
}

bool to_double(std::string_view s, double& v) {
  if (s.empty() || s.size() > 40) return false;
  std::string tmp(s);
  errno = 0;
  char* end = nullptr;
  double x = std::strtod(tmp.c_str(), &end);
  if (errno != 0 || end == tmp.c_str() || *end != '\0' || !std::isfinite(x)) return false;
  v = x;
  return true;
}

bool ms_to_ns(std::string_view s, int64_t& ns) {
  double ms = 0;
  if (!to_double(s, ms) || ms < 0 || ms > 3.6e6) return false;  // at most one hour
  ns = static_cast<int64_t>(std::llround(ms * 1e6));
  return true;
}

bool parse_kind(std::string_view s, Kind& k) {
  if (s == "drop") { k = Kind::Drop; return true; }
  if (s == "delay") { k = Kind::Delay; return true; }
  if (s == "dup" || s == "duplicate") { k = Kind::Duplicate; return true; }
  if (s == "reorder") { k = Kind::Reorder; return true; }
  if (s == "flip") { k = Kind::Flip; return true; }
  return false;
}

bool parse_id(std::string_view v, IdMatch& m) {
  if (v == "*" || v == "any") {
    m.id = 0;
    m.mask = 0;
    return true;
  }
  auto slash = v.find('/');
  uint64_t id = 0, mask = CAN_EFF_MASK;
  if (!to_u64(v.substr(0, slash), id) || id > CAN_EFF_MASK) return false;
  if (slash != std::string_view::npos && (!to_u64(v.substr(slash + 1), mask) || mask > CAN_EFF_MASK))
    return false;
  m.id = static_cast<uint32_t>(id);
  m.mask = static_cast<uint32_t>(mask);
  return true;
}

std::string fmt_ms(int64_t ns) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", static_cast<double>(ns) / 1e6);
  return b;
}

}  // namespace

bool parse_rule(std::string_view text, Rule& out, std::string& err) {
  auto words = split_ws(text);
  if (words.empty()) {
    err = "empty rule (expected: KIND id=ID [key=value ...])";
    return false;
  }
  Rule r;
  if (!parse_kind(words[0], r.kind)) {
    err = "unknown rule kind '" + std::string(words[0]) + "' (drop, delay, dup, reorder, flip)";
    return false;
  }
  bool have_id = false;
  for (size_t i = 1; i < words.size(); ++i) {
    auto w = words[i];
    auto eq = w.find('=');
    if (eq == std::string_view::npos || eq == 0) {
      err = "rule token '" + std::string(w) + "' is not key=value";
      return false;
    }
    auto key = w.substr(0, eq);
    auto val = w.substr(eq + 1);
    auto bad = [&](const char* what) {
      err = "rule key " + std::string(key) + ": bad value '" + std::string(val) + "' (" + what + ")";
      return false;
    };
    uint64_t u = 0;
    if (key == "id") {
      if (!parse_id(val, r.match)) return bad("ID, ID/MASK or * with ID <= 0x1FFFFFFF");
      have_id = true;
    } else if (key == "dir") {
      if (!parse_dir(val, r.dir)) return bad("ab, ba or both");
    } else if (key == "p") {
      if (!to_double(val, r.probability) || r.probability < 0 || r.probability > 1)
        return bad("probability in [0, 1]");
    } else if (key == "from_s") {
      if (!to_double(val, r.from_s) || r.from_s < 0) return bad("simulation seconds >= 0");
    } else if (key == "to_s") {
      if (!to_double(val, r.to_s) || r.to_s < 0) return bad("simulation seconds >= 0");
    } else if (key == "n") {
      if (!to_u64(val, r.limit)) return bad("count >= 0");
    } else if (key == "ms" && r.kind == Kind::Delay) {
      if (!ms_to_ns(val, r.delay_ns)) return bad("milliseconds in [0, 3.6e6]");
    } else if (key == "jitter_ms" && r.kind == Kind::Delay) {
      if (!ms_to_ns(val, r.jitter_ns)) return bad("milliseconds in [0, 3.6e6]");
    } else if (key == "copies" && r.kind == Kind::Duplicate) {
      if (!to_u64(val, u) || u < 1 || u > 64) return bad("1..64");
      r.copies = static_cast<uint32_t>(u);
    } else if (key == "gap_ms" && r.kind == Kind::Duplicate) {
      if (!ms_to_ns(val, r.gap_ns)) return bad("milliseconds in [0, 3.6e6]");
    } else if (key == "hold_ms" && r.kind == Kind::Reorder) {
      if (!ms_to_ns(val, r.hold_ns)) return bad("milliseconds in [0, 3.6e6]");
    } else if (key == "byte" && r.kind == Kind::Flip) {
      if (!to_u64(val, u) || u > 7) return bad("0..7");
      r.byte_index = static_cast<int>(u);
    } else if (key == "mask" && r.kind == Kind::Flip) {
      if (!to_u64(val, u) || u < 1 || u > 0xFF) return bad("1..0xFF");
      r.bit_mask = static_cast<uint8_t>(u);
    } else if (key == "bits" && r.kind == Kind::Flip) {
      if (!to_u64(val, u) || u < 1 || u > 64) return bad("1..64");
      r.bits = static_cast<uint32_t>(u);
    } else {
      err = "unknown key '" + std::string(key) + "' for rule " + std::string(kind_name(r.kind));
      return false;
    }
  }
  if (r.from_s >= 0 && r.to_s >= 0 && r.to_s <= r.from_s) {
    err = "rule window to_s must be greater than from_s";
    return false;
  }
  if (!have_id) {
    err = "rule " + std::string(kind_name(r.kind)) + " needs id=ID (or id=* for every frame)";
    return false;
  }
  out = r;
  return true;
}

std::string format_rule(const Rule& r) {
  char b[256];
  std::string s(kind_name(r.kind));
  if (r.match.mask == 0) {
    s += " id=*";
  } else if (r.match.mask == CAN_EFF_MASK) {
    std::snprintf(b, sizeof b, " id=0x%X", r.match.id);
    s += b;
  } else {
    std::snprintf(b, sizeof b, " id=0x%X/0x%X", r.match.id, r.match.mask);
    s += b;
  }
  s += " dir=" + std::string(dir_name(r.dir));
  std::snprintf(b, sizeof b, " p=%g", r.probability);
  s += b;
  switch (r.kind) {
    case Kind::Delay: s += " ms=" + fmt_ms(r.delay_ns) + " jitter_ms=" + fmt_ms(r.jitter_ns); break;
    case Kind::Duplicate:
      s += " copies=" + std::to_string(r.copies) + " gap_ms=" + fmt_ms(r.gap_ns);
      break;
    case Kind::Reorder: s += " hold_ms=" + fmt_ms(r.hold_ns); break;
    case Kind::Flip:
      if (r.byte_index >= 0) s += " byte=" + std::to_string(r.byte_index);
      if (r.bit_mask != 0) {
        std::snprintf(b, sizeof b, " mask=0x%02X", r.bit_mask);
        s += b;
      } else {
        s += " bits=" + std::to_string(r.bits);
      }
      break;
    case Kind::Drop: break;
  }
  if (r.limit > 0) s += " n=" + std::to_string(r.limit);
  if (r.from_s >= 0) s += " from_s=" + round_trip_text(r.from_s);
  if (r.to_s >= 0) s += " to_s=" + round_trip_text(r.to_s);
  return s;
}

// ---------------------------------------------------------------------------------------------

Rng::Rng(uint64_t seed) {
  uint64_t x = seed;
  for (auto& s : s_) {
    x += 0x9E3779B97F4A7C15ull;
    uint64_t z = x;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    s = z ^ (z >> 31);
  }
}

uint64_t Rng::next() {
  auto rotl = [](uint64_t v, int k) { return (v << k) | (v >> (64 - k)); };
  const uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::uniform01() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

uint64_t Rng::below(uint64_t n) { return n <= 1 ? 0 : next() % n; }

// ---------------------------------------------------------------------------------------------

Impairer::Impairer(uint64_t seed, size_t max_queue) : rng_(seed), max_queue_(max_queue) {}

int Impairer::add_rule(const Rule& r) {
  if (rules_.size() >= kMaxRules) return 0;
  int h = next_handle_++;
  rules_.push_back(RuleEntry{h, r, 0, 0});
  return h;
}

bool Impairer::remove_rule(int handle) {
  auto it = std::find_if(rules_.begin(), rules_.end(),
                         [&](const RuleEntry& e) { return e.handle == handle; });
  if (it == rules_.end()) return false;
  rules_.erase(it);
  return true;
}

void Impairer::clear_rules() { rules_.clear(); }

void Impairer::set_cut(DirSel sel, bool cut, int64_t /*now_ns*/) {
  for (int i = 0; i < 2; ++i) {
    Dir d = static_cast<Dir>(i);
    if (!dir_selected(sel, d)) continue;
    cut_[i] = cut;
    if (!cut) continue;
    auto keep = std::remove_if(heap_.begin(), heap_.end(),
                               [&](const Queued& q) { return q.out.dir == d; });
    c_.dropped_cut += static_cast<uint64_t>(heap_.end() - keep);
    heap_.erase(keep, heap_.end());
    if (held_[i]) {
      ++c_.dropped_cut;
      held_[i].reset();
    }
  }
  auto later = [](const Queued& a, const Queued& b) {
    return a.due_ns != b.due_ns ? a.due_ns > b.due_ns : a.seq > b.seq;
  };
  std::make_heap(heap_.begin(), heap_.end(), later);
}

bool Impairer::fires(RuleEntry& e, const ::can_frame& f, Dir d) {
  if (!dir_selected(e.rule.dir, d) || !e.rule.match.matches(f)) return false;
  if (e.rule.limit > 0 && e.applied >= e.rule.limit) return false;
  if (e.rule.from_s >= 0 && !(sim_t_ >= e.rule.from_s)) return false;
  if (e.rule.to_s >= 0 && !(sim_t_ < e.rule.to_s)) return false;
  ++e.matched;
  // Draw only for p < 1 so that deterministic rules do not consume random numbers.
  if (e.rule.probability < 1.0 && !(rng_.uniform01() < e.rule.probability)) return false;
  ++e.applied;
  return true;
}

void Impairer::enqueue(const OutFrame& o, int64_t due_ns) {
  if (heap_.size() >= max_queue_) {
    ++c_.queue_overflow;
    return;
  }
  auto later = [](const Queued& a, const Queued& b) {
    return a.due_ns != b.due_ns ? a.due_ns > b.due_ns : a.seq > b.seq;
  };
  heap_.push_back(Queued{due_ns, seq_++, o});
  std::push_heap(heap_.begin(), heap_.end(), later);
}

void Impairer::release_held(Dir d, int64_t due_ns) {
  auto& h = held_[static_cast<int>(d)];
  if (!h) return;
  OutFrame o = h->out;
  h.reset();
  enqueue(o, due_ns);
}

void Impairer::submit(const ::can_frame& f, Dir d, int64_t now_ns) {
  const int di = static_cast<int>(d);
  ++c_.rx[di];
  if (cut_[di]) {
    ++c_.dropped_cut;
    return;
  }
  for (auto& e : rules_) {
    if (e.rule.kind == Kind::Drop && fires(e, f, d)) {
      ++c_.dropped_rule;
      return;
    }
  }
  OutFrame o{d, f};
  for (auto& e : rules_) {
    if (e.rule.kind != Kind::Flip || !fires(e, f, d)) continue;
    const uint8_t dlc = std::min<uint8_t>(o.frame.len, CAN_MAX_DLEN);
    if (dlc == 0) continue;  // nothing to corrupt in an empty or remote frame
    if (e.rule.bit_mask != 0) {
      const int byte = e.rule.byte_index >= 0 ? e.rule.byte_index : static_cast<int>(rng_.below(dlc));
      if (byte >= dlc) continue;
      o.frame.data[byte] = static_cast<uint8_t>(o.frame.data[byte] ^ e.rule.bit_mask);
    } else {
      for (uint32_t k = 0; k < e.rule.bits; ++k) {
        const int byte = e.rule.byte_index >= 0 ? e.rule.byte_index : static_cast<int>(rng_.below(dlc));
        if (byte >= dlc) break;
        o.frame.data[byte] = static_cast<uint8_t>(o.frame.data[byte] ^ (1u << rng_.below(8)));
      }
    }
    ++c_.flipped;
  }
  uint32_t extra = 0;
  int64_t gap_ns = 0;
  for (auto& e : rules_) {
    if (e.rule.kind == Kind::Duplicate && fires(e, f, d)) {
      extra += e.rule.copies;
      gap_ns = std::max(gap_ns, e.rule.gap_ns);
    }
  }
  int64_t delay_ns = 0;
  bool delayed = false;
  for (auto& e : rules_) {
    if (e.rule.kind != Kind::Delay || !fires(e, f, d)) continue;
    int64_t dl = e.rule.delay_ns;
    if (e.rule.jitter_ns > 0) {
      const uint64_t span = static_cast<uint64_t>(2 * e.rule.jitter_ns + 1);
      dl += static_cast<int64_t>(rng_.below(span)) - e.rule.jitter_ns;
    }
    delay_ns += std::max<int64_t>(dl, 0);
    delayed = true;
  }
  if (delayed) ++c_.delayed;
  bool hold = false;
  int64_t hold_ns = 0;
  if (!held_[di]) {
    for (auto& e : rules_) {
      if (e.rule.kind == Kind::Reorder && fires(e, f, d)) {
        hold = true;
        hold_ns = e.rule.hold_ns;
        break;
      }
    }
  }
  const int64_t due = now_ns + delay_ns;
  if (hold) {
    ++c_.reordered;
    held_[di] = Held{due + hold_ns, o};
    return;  // copies of a held frame are not made: the reorder is the impairment
  }
  enqueue(o, due);
  for (uint32_t k = 1; k <= extra; ++k) {
    enqueue(o, due + static_cast<int64_t>(k) * gap_ns);
    ++c_.duplicated;
  }
  release_held(d, due);
}

void Impairer::observe_sim_time(double t_s, int64_t now_ns) {
  if (!std::isfinite(t_s)) return;
  if (t_s > sim_t_) sim_t_ = t_s;  // monotonic: a replayed old sample does not move it back
  t_s = sim_t_;
  for (size_t i = 0; i < scheduled_.size();) {
    if (scheduled_[i].at_s <= t_s) {
      const Dir d = scheduled_[i].dir;
      if (cut_[static_cast<int>(d)]) {
        ++c_.dropped_cut;
      } else {
        enqueue(OutFrame{d, scheduled_[i].frame}, now_ns);
        ++c_.scheduled_sent;
      }
      scheduled_.erase(scheduled_.begin() + static_cast<std::ptrdiff_t>(i));
    } else {
      ++i;
    }
  }
}

bool parse_scheduled(std::string_view text, Scheduled& out, std::string& err) {
  auto w = split_ws(text);
  if (w.size() != 3) {
    err = "expected AT_S ab|ba FRAME (e.g. 3600 ab 210#...)";
    return false;
  }
  Scheduled s;
  DirSel d = DirSel::Both;
  if (!to_double(w[0], s.at_s) || s.at_s < 0) {
    err = "bad simulation time '" + std::string(w[0]) + "' (seconds >= 0)";
    return false;
  }
  if (!parse_dir(w[1], d) || d == DirSel::Both) {
    err = "bad direction '" + std::string(w[1]) + "' (ab or ba)";
    return false;
  }
  s.dir = d == DirSel::AtoB ? Dir::AtoB : Dir::BtoA;
  const auto fr = w[2];
  const auto hash = fr.find('#');
  uint64_t id = 0;
  if (hash == std::string_view::npos || hash == 0 || hash > 8 || !to_u64("0x" + std::string(fr.substr(0, hash)), id) ||
      id > CAN_EFF_MASK) {
    err = "bad frame '" + std::string(fr) + "' (cansend syntax, e.g. 210#0102)";
    return false;
  }
  const auto data = fr.substr(hash + 1);
  if (data.size() % 2 != 0 || data.size() > 16) {
    err = "bad frame data in '" + std::string(fr) + "' (0..8 hex byte pairs)";
    return false;
  }
  s.frame.can_id = static_cast<uint32_t>(id) | (hash > 3 ? CAN_EFF_FLAG : 0u);
  s.frame.len = static_cast<uint8_t>(data.size() / 2);
  for (size_t i = 0; i < data.size(); i += 2) {
    uint64_t byte = 0;
    const std::string hex = "0x" + std::string(data.substr(i, 2));
    if (!std::isxdigit(static_cast<unsigned char>(data[i])) || !std::isxdigit(static_cast<unsigned char>(data[i + 1])) ||
        !to_u64(hex, byte)) {
      err = "bad frame data in '" + std::string(fr) + "' (hex digits)";
      return false;
    }
    s.frame.data[i / 2] = static_cast<uint8_t>(byte);
  }
  out = s;
  return true;
}

size_t Impairer::pop_due(int64_t now_ns, std::vector<OutFrame>& out) {
  for (int i = 0; i < 2; ++i) {
    if (held_[i] && held_[i]->deadline_ns <= now_ns) release_held(static_cast<Dir>(i), held_[i]->deadline_ns);
  }
  auto later = [](const Queued& a, const Queued& b) {
    return a.due_ns != b.due_ns ? a.due_ns > b.due_ns : a.seq > b.seq;
  };
  size_t n = 0;
  while (!heap_.empty() && heap_.front().due_ns <= now_ns) {
    std::pop_heap(heap_.begin(), heap_.end(), later);
    out.push_back(heap_.back().out);
    ++c_.fwd[static_cast<int>(heap_.back().out.dir)];
    heap_.pop_back();
    ++n;
  }
  return n;
}

std::optional<int64_t> Impairer::next_due_ns() const {
  std::optional<int64_t> t;
  if (!heap_.empty()) t = heap_.front().due_ns;
  for (const auto& h : held_) {
    if (h && (!t || h->deadline_ns < *t)) t = h->deadline_ns;
  }
  return t;
}

std::string Impairer::counters_line() const {
  char b[512];
  std::snprintf(b, sizeof b,
                "rx_ab=%llu rx_ba=%llu fwd_ab=%llu fwd_ba=%llu dropped_rule=%llu dropped_cut=%llu "
                "duplicated=%llu delayed=%llu reordered=%llu flipped=%llu queue_overflow=%llu "
                "scheduled_sent=%llu sim_t=%.3f",
                static_cast<unsigned long long>(c_.rx[0]), static_cast<unsigned long long>(c_.rx[1]),
                static_cast<unsigned long long>(c_.fwd[0]), static_cast<unsigned long long>(c_.fwd[1]),
                static_cast<unsigned long long>(c_.dropped_rule),
                static_cast<unsigned long long>(c_.dropped_cut),
                static_cast<unsigned long long>(c_.duplicated),
                static_cast<unsigned long long>(c_.delayed),
                static_cast<unsigned long long>(c_.reordered),
                static_cast<unsigned long long>(c_.flipped),
                static_cast<unsigned long long>(c_.queue_overflow),
                static_cast<unsigned long long>(c_.scheduled_sent), sim_t_);
  return b;
}

std::string handle_command(Impairer& imp, std::string_view line, int64_t now_ns) {
  auto words = split_ws(line);
  if (words.empty()) return "err empty command (add, del, clear, cut, restore, stats, rules, at)";
  const auto cmd = words[0];
  if (cmd == "add") {
    const auto pos = line.find("add");
    Rule r;
    std::string err;
    if (!parse_rule(line.substr(pos + 3), r, err)) return "err " + err;
    const int h = imp.add_rule(r);
    if (h == 0)
      return "err rule table full (" + std::to_string(Impairer::kMaxRules) + " rules): del or clear first";
    return "ok handle=" + std::to_string(h);
  }
  if (cmd == "del") {
    uint64_t h = 0;
    if (words.size() != 2 || !to_u64(words[1], h) || h > 1'000'000'000ull)
      return "err usage: del HANDLE";
    return imp.remove_rule(static_cast<int>(h)) ? "ok" : "err no rule with handle " + std::string(words[1]);
  }
  if (cmd == "clear") {
    if (words.size() != 1) return "err usage: clear";
    imp.clear_rules();
    return "ok";
  }
  if (cmd == "cut" || cmd == "restore") {
    DirSel d = DirSel::Both;
    if (words.size() > 2 || (words.size() == 2 && !parse_dir(words[1], d)))
      return "err usage: " + std::string(cmd) + " [ab|ba|both]";
    imp.set_cut(d, cmd == "cut", now_ns);
    return "ok";
  }
  if (cmd == "stats") {
    if (words.size() != 1) return "err usage: stats";
    return "ok " + imp.counters_line() + " queued=" + std::to_string(imp.queued()) +
           " cut_ab=" + (imp.is_cut(Dir::AtoB) ? "1" : "0") +
           " cut_ba=" + (imp.is_cut(Dir::BtoA) ? "1" : "0");
  }
  if (cmd == "at") {
    Scheduled sch;
    std::string err;
    if (!parse_scheduled(line.substr(line.find("at") + 2), sch, err)) return "err " + err;
    if (!imp.schedule(sch))
      return "err schedule full (" + std::to_string(Impairer::kMaxScheduled) + " frames pending)";
    return "ok";
  }
  if (cmd == "rules") {
    if (words.size() != 1) return "err usage: rules";
    std::string s = "ok " + std::to_string(imp.rules().size()) + " rules";
    for (const auto& e : imp.rules()) {
      s += "; #" + std::to_string(e.handle) + " " + format_rule(e.rule) +
           " matched=" + std::to_string(e.matched) + " applied=" + std::to_string(e.applied);
    }
    return s;
  }
  std::string c(cmd.substr(0, 32));
  return "err unknown command '" + c + "' (add, del, clear, cut, restore, stats, rules, at)";
}

}  // namespace tether::can::gw
