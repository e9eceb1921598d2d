#include "common/json.hpp"

#include <cerrno>
#include <cstring>

namespace tether {

std::string json_line(const Json& j) {
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

bool write_json_line(std::FILE* f, const Json& j) {
  const std::string s = json_line(j) + '\n';
  const bool wrote = std::fwrite(s.data(), 1, s.size(), f) == s.size();
  const bool flushed = std::fflush(f) == 0;
  return wrote && flushed;
}

bool write_json_file(const std::string& path, const Json& j, std::string& err) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    err = "cannot write " + path + ": " + std::strerror(errno);
    return false;
  }
  bool ok = write_json_line(f, j);
  const int saved = errno;
  ok = (std::fclose(f) == 0) && ok;
  if (!ok) err = "writing " + path + " failed: " + std::strerror(saved != 0 ? saved : errno);
  return ok;
}

}  // namespace tether
