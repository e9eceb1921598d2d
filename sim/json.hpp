// Minimal JSON writer for tether-sim's --json output (one object per run).
//
// Contract: produces valid JSON (RFC 8259). Numbers are written with 12 significant digits;
// non-finite numbers (which JSON cannot carry) are written as null. Strings are escaped.
// Misuse (a value without a key inside an object, unbalanced end_*) is a programmer error and
// asserts.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace tether::sim {

class JsonWriter {
 public:
  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  JsonWriter& key(std::string_view k);
  JsonWriter& value(double v);
  JsonWriter& value(bool v);
  JsonWriter& value(std::string_view v);
  JsonWriter& value(const char* v) { return value(std::string_view(v)); }
  JsonWriter& null();

  // Shorthands for key(k).value(v).
  template <class T>
  JsonWriter& field(std::string_view k, const T& v) {
    return key(k).value(v);
  }

  const std::string& str() const { return out_; }

 private:
  void before_value();
  std::string out_;
  struct Level {
    bool object;
    bool empty;
  };
  std::vector<Level> stack_;
  bool after_key_ = false;
};

std::string json_escape(std::string_view s);

}  // namespace tether::sim
