#include "can/codec/secoc.hpp"

#include <fcntl.h>
#include <openssl/core_names.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/params.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <utility>

namespace tether::can::secoc {

// ---- Cmac ------------------------------------------------------------------------------------
Cmac::Cmac(const Key& key) {
  EVP_MAC* mac = EVP_MAC_fetch(nullptr, "CMAC", nullptr);
  if (mac == nullptr) return;
  ctx_ = EVP_MAC_CTX_new(mac);
  EVP_MAC_free(mac);  // the context keeps its own reference
  if (ctx_ == nullptr) return;
  char cipher[] = "AES-128-CBC";
  const OSSL_PARAM params[] = {OSSL_PARAM_construct_utf8_string(OSSL_MAC_PARAM_CIPHER, cipher, 0),
                               OSSL_PARAM_construct_end()};
  if (EVP_MAC_init(ctx_, key.data(), key.size(), params) != 1) {
    EVP_MAC_CTX_free(ctx_);
    ctx_ = nullptr;
  }
}

Cmac::~Cmac() { EVP_MAC_CTX_free(ctx_); }
Cmac::Cmac(Cmac&& o) noexcept : ctx_(std::exchange(o.ctx_, nullptr)) {}
Cmac& Cmac::operator=(Cmac&& o) noexcept {
  if (this != &o) {
    EVP_MAC_CTX_free(ctx_);
    ctx_ = std::exchange(o.ctx_, nullptr);
  }
  return *this;
}

bool Cmac::tag(std::span<const uint8_t> message, Tag& out) {
  out.fill(0);
  if (ctx_ == nullptr) return false;
  // Re-initialising with no key restarts the computation with the key set at construction.
  if (EVP_MAC_init(ctx_, nullptr, 0, nullptr) != 1) return false;
  if (!message.empty() && EVP_MAC_update(ctx_, message.data(), message.size()) != 1) return false;
  std::size_t n = 0;
  if (EVP_MAC_final(ctx_, out.data(), &n, out.size()) != 1 || n != out.size()) {
    out.fill(0);
    return false;
  }
  return true;
}

// ---- keys ------------------------------------------------------------------------------------
bool KeySet::any() const {
  for (const auto& k : keys)
    if (k) return true;
  return false;
}

const std::optional<Key>& KeySet::key(FrameId id) const {
  static const std::optional<Key> kNone;
  const int i = protected_index(id);
  return i < 0 ? kNone : keys[static_cast<std::size_t>(i)];
}

namespace {
int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// Splits `line` into whitespace-separated words (at most 3 kept: more is an error anyway).
std::size_t words(std::string_view line, std::array<std::string_view, 3>& w) {
  std::size_t n = 0, i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    if (i == line.size()) break;
    const std::size_t b = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (n < w.size()) w[n] = line.substr(b, i - b);
    ++n;
  }
  return n;
}
}  // namespace

bool parse_keys(std::string_view text, KeySet& out, std::string& error) {
  KeySet ks;
  std::optional<Key> fallback;
  std::array<bool, kProtectedCount> own{};
  std::size_t line_no = 0;
  while (!text.empty()) {
    ++line_no;
    const std::size_t nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view{} : text.substr(nl + 1);
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    std::array<std::string_view, 3> w{};
    const std::size_t n = words(line, w);
    if (n == 0) continue;
    const std::string where = "line " + std::to_string(line_no) + ": ";
    if (n != 2) {
      error = where + "expected NAME HEX (a protected frame's name or *, then 32 hex digits)";
      return false;
    }
    Key key{};
    if (w[1].size() != 2 * kKeyBytes) {
      error = where + "key must be 32 hex digits (AES-128), got " + std::to_string(w[1].size()) + " characters";
      return false;
    }
    for (std::size_t i = 0; i < kKeyBytes; ++i) {
      const int hi = hex_value(w[1][2 * i]), lo = hex_value(w[1][2 * i + 1]);
      if (hi < 0 || lo < 0) {
        error = where + "key is not hexadecimal";
        return false;
      }
      key[i] = static_cast<uint8_t>(hi << 4 | lo);
    }
    if (w[0] == "*") {
      if (fallback) {
        error = where + "second '*' entry";
        return false;
      }
      fallback = key;
      continue;
    }
    int idx = -1;
    for (std::size_t i = 0; i < kProtectedCount; ++i)
      if (frame_spec(kProtectedFrames[i]).name == w[0]) idx = static_cast<int>(i);
    if (idx < 0) {
      std::string names;
      for (FrameId p : kProtectedFrames) names += std::string(frame_spec(p).name) + ", ";
      error = where + "unknown frame '" + std::string(w[0]) + "' (" + names + "or *)";
      return false;
    }
    const auto i = static_cast<std::size_t>(idx);
    if (own[i]) {
      error = where + "second entry for " + std::string(w[0]);
      return false;
    }
    own[i] = true;
    ks.keys[i] = key;
  }
  for (std::size_t i = 0; i < kProtectedCount; ++i)
    if (!own[i] && fallback) ks.keys[i] = fallback;
  if (!ks.any()) {
    error = "no key in the file";
    return false;
  }
  out = ks;
  return true;
}

bool load_key_file(const std::string& path, KeySet& out, std::string& error) {
  const std::string what = "key file " + path + ": ";
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    const int e = errno;
    error = what + (e == ELOOP ? std::string("is a symbolic link (not followed)") : std::strerror(e));
    return false;
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    error = what + std::strerror(errno);
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    error = what + "not a regular file";
    return false;
  }
  if (st.st_uid != ::geteuid()) {
    error = what + "owned by uid " + std::to_string(st.st_uid) + ", must be owned by uid " + std::to_string(::geteuid());
    return false;
  }
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    error = what + "mode " + mode + ", must be 0600 (no group or other access)";
    return false;
  }
  constexpr std::size_t kMaxBytes = 64 * 1024;
  std::string text;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      error = what + std::strerror(errno);
      return false;
    }
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
    if (text.size() > kMaxBytes) {
      error = what + "larger than 64 KiB";
      return false;
    }
  }
  std::string perr;
  if (!parse_keys(text, out, perr)) {
    error = what + perr;
    return false;
  }
  return true;
}

// ---- MAC input, freshness ----------------------------------------------------------------------
std::size_t mac_input(const FrameSpec& spec, const ::can_frame& f, uint64_t freshness, std::array<uint8_t, 18>& out) {
  std::size_t n = 0;
  out[n++] = static_cast<uint8_t>(spec.data_id & 0xFFu);
  out[n++] = static_cast<uint8_t>(spec.data_id >> 8);
  const std::size_t len = f.len < kMaxDlc ? f.len : kMaxDlc;
  for (std::size_t i = 0; i < len; ++i) out[n++] = f.data[i];
  for (int b = 0; b < 8; ++b) out[n++] = static_cast<uint8_t>(freshness >> (8 * b));
  return n;
}

uint64_t reconstruct_freshness(uint32_t low, uint64_t reference) {
  constexpr uint64_t kSpan = 1ull << 32, kHalf = 1ull << 31;
  uint64_t c = (reference & ~(kSpan - 1)) | low;
  if (c > reference && c - reference > kHalf && c >= kSpan) c -= kSpan;
  else if (c < reference && reference - c > kHalf) c += kSpan;
  return c;
}

int64_t wall_minus_monotonic_ns() {
  timespec w{}, m{};
  clock_gettime(CLOCK_REALTIME, &w);
  clock_gettime(CLOCK_MONOTONIC, &m);
  return (static_cast<int64_t>(w.tv_sec) - static_cast<int64_t>(m.tv_sec)) * 1'000'000'000 +
         (static_cast<int64_t>(w.tv_nsec) - static_cast<int64_t>(m.tv_nsec));
}

namespace {
bool mac_of(Cmac& mac, const FrameSpec& spec, const ::can_frame& f, uint64_t fv, std::array<uint8_t, kMacBytes>& out) {
  std::array<uint8_t, 18> m{};
  const std::size_t n = mac_input(spec, f, fv, m);
  Tag t{};
  if (!mac.tag(std::span<const uint8_t>(m.data(), n), t)) return false;
  for (std::size_t i = 0; i < kMacBytes; ++i) out[i] = t[i];
  return true;
}

bool classic(const ::can_frame& f) { return (f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) == 0; }

int protected_index_of(const ::can_frame& f) {
  if (!classic(f)) return -1;
  const FrameSpec* spec = find_frame(f.can_id & CAN_SFF_MASK);
  return spec == nullptr ? -1 : protected_index(spec->key);
}
}  // namespace

// ---- Signer ----------------------------------------------------------------------------------
Signer::Signer(const KeySet& keys) {
  for (std::size_t i = 0; i < kProtectedCount; ++i) {
    if (keys.keys[i]) {
      mac_[i].emplace(*keys.keys[i]);
      enabled_ = true;
    }
  }
}

bool Signer::signs(FrameId id) const {
  const int i = protected_index(id);
  return i >= 0 && mac_[static_cast<std::size_t>(i)].has_value();
}

bool Signer::sign(const ::can_frame& f, uint64_t fv_clock_us, ::can_frame& auth) {
  const int idx = protected_index_of(f);
  if (idx < 0) return false;
  const auto i = static_cast<std::size_t>(idx);
  if (!mac_[i]) return false;
  const uint64_t fv = fv_clock_us > last_fv_[i] ? fv_clock_us : last_fv_[i] + 1;
  std::array<uint8_t, kMacBytes> m{};
  const FrameSpec& spec = frame_spec(kProtectedFrames[i]);
  if (!mac_of(*mac_[i], spec, f, fv, m)) return false;
  ::can_frame a{};
  a.can_id = auth_can_id(kProtectedFrames[i]);
  a.len = kAuthDlc;
  for (std::size_t b = 0; b < kFreshnessTxBytes; ++b) a.data[b] = static_cast<uint8_t>(fv >> (8 * b));
  for (std::size_t b = 0; b < kMacBytes; ++b) a.data[kFreshnessTxBytes + b] = m[b];
  auth = a;
  last_fv_[i] = fv;
  ++signed_;
  return true;
}

uint64_t Signer::last_freshness(FrameId id) const {
  const int i = protected_index(id);
  return i < 0 ? 0 : last_fv_[static_cast<std::size_t>(i)];
}

// ---- Verifier --------------------------------------------------------------------------------
std::string_view to_string(Reject r) {
  switch (r) {
    case Reject::BadMac: return "bad_mac";
    case Reject::StaleFreshness: return "stale_freshness";
    case Reject::MissingAuth: return "missing_auth";
    case Reject::NoKey: return "no_key";
    case Reject::UnpairedAuth: return "unpaired_auth";
    case Reject::Count: break;
  }
  return "?";
}

uint64_t VerifierCounters::rejected_total() const {
  uint64_t n = 0;
  for (uint64_t v : rejected) n += v;
  return n;
}
uint64_t VerifierCounters::verified_total() const {
  uint64_t n = 0;
  for (uint64_t v : verified_by_frame) n += v;
  return n;
}

Verifier::Verifier(const KeySet& keys, std::span<const FrameId> verified, VerifierConfig cfg)
    : cfg_(cfg), enabled_(keys.any()) {
  for (FrameId id : verified) {
    const int i = protected_index(id);
    if (i < 0) continue;
    Stream& s = s_[static_cast<std::size_t>(i)];
    s.verify = true;
    if (keys.keys[static_cast<std::size_t>(i)]) s.mac.emplace(*keys.keys[static_cast<std::size_t>(i)]);
  }
}

bool Verifier::verifies(FrameId id) const {
  const int i = protected_index(id);
  return enabled_ && i >= 0 && s_[static_cast<std::size_t>(i)].verify;
}

uint64_t Verifier::newest_freshness(FrameId id) const {
  const int i = protected_index(id);
  return i < 0 ? 0 : s_[static_cast<std::size_t>(i)].newest_fv;
}

void Verifier::reject(std::size_t stream, Reject r) {
  ++c_.rejected[static_cast<std::size_t>(r)];
  ++c_.rejected_by_frame[stream][static_cast<std::size_t>(r)];
}

void Verifier::drop_held(Stream& s, std::size_t stream, std::size_t n) {
  if (n > s.n_held) n = s.n_held;
  for (std::size_t k = 0; k < n; ++k) reject(stream, Reject::MissingAuth);
  for (std::size_t k = n; k < s.n_held; ++k) s.held[k - n] = s.held[k];
  s.n_held -= n;
}

void Verifier::expire(uint64_t fv_clock_us) {
  if (!enabled_) return;  // nothing is ever held without keys
  for (std::size_t i = 0; i < kProtectedCount; ++i) {
    Stream& s = s_[i];
    std::size_t n = 0;
    while (n < s.n_held && fv_clock_us > s.held[n].since_us && fv_clock_us - s.held[n].since_us > cfg_.max_hold_us) ++n;
    if (n > 0) drop_held(s, i, n);
  }
}

const ::can_frame* Verifier::on_frame(const ::can_frame& f, uint64_t fv_clock_us) {
  if (!enabled_) {  // no keys: the same outcome as below without the hold bookkeeping
    if (classic(f) && auth_index(f.can_id & CAN_SFF_MASK) >= 0) {
      ++c_.auth_ignored;
      return nullptr;
    }
    ++c_.passed;
    return &f;
  }
  expire(fv_clock_us);
  const int ai = classic(f) ? auth_index(f.can_id & CAN_SFF_MASK) : -1;
  if (ai >= 0) {
    const auto i = static_cast<std::size_t>(ai);
    if (!enabled_ || !s_[i].verify) {
      ++c_.auth_ignored;
      return nullptr;
    }
    return on_auth(i, f, fv_clock_us);
  }
  const int pi = enabled_ ? protected_index_of(f) : -1;
  if (pi < 0 || !s_[static_cast<std::size_t>(pi)].verify) {
    ++c_.passed;
    return &f;
  }
  const auto i = static_cast<std::size_t>(pi);
  Stream& s = s_[i];
  if (!s.mac) {
    reject(i, Reject::NoKey);
    return nullptr;
  }
  if (s.n_held == kHeldPerStream) drop_held(s, i, 1);
  s.held[s.n_held++] = Held{f, fv_clock_us};
  return nullptr;
}

const ::can_frame* Verifier::on_auth(std::size_t i, const ::can_frame& f, uint64_t fv_clock_us) {
  Stream& s = s_[i];
  if (!s.mac) {
    reject(i, Reject::NoKey);
    return nullptr;
  }
  if (s.n_held == 0) {
    reject(i, Reject::UnpairedAuth);
    return nullptr;
  }
  if (f.len != kAuthDlc) {
    reject(i, Reject::BadMac);
    return nullptr;
  }
  uint32_t low = 0;
  for (std::size_t b = 0; b < kFreshnessTxBytes; ++b) low |= static_cast<uint32_t>(f.data[b]) << (8 * b);
  const uint64_t fv = reconstruct_freshness(low, fv_clock_us);
  const FrameSpec& spec = frame_spec(kProtectedFrames[i]);
  // Newest held frame first: the authenticator follows its frame.
  std::size_t found = s.n_held;
  for (std::size_t k = s.n_held; k-- > 0;) {
    std::array<uint8_t, kMacBytes> m{};
    if (!mac_of(*s.mac, spec, s.held[k].frame, fv, m)) continue;
    if (CRYPTO_memcmp(m.data(), f.data + kFreshnessTxBytes, kMacBytes) == 0) {
      found = k;
      break;
    }
  }
  if (found == s.n_held) {
    reject(i, Reject::BadMac);
    return nullptr;
  }
  const bool too_old = fv_clock_us > cfg_.max_age_us && fv < fv_clock_us - cfg_.max_age_us;
  const bool not_newer = s.have_fv && fv <= s.newest_fv;
  const ::can_frame frame = s.held[found].frame;
  for (std::size_t k = found + 1; k < s.n_held; ++k) s.held[k - 1] = s.held[k];
  --s.n_held;
  if (too_old || not_newer) {  // an authentic frame, but an old one: a replay
    reject(i, Reject::StaleFreshness);
    return nullptr;
  }
  drop_held(s, i, found);  // held before the authenticated one: never authenticated
  s.newest_fv = fv;
  s.have_fv = true;
  ++c_.verified_by_frame[i];
  released_ = frame;
  return &released_;
}

}  // namespace tether::can::secoc
