// The one JSON writer of every program's summaries and status lines: nlohmann::ordered_json
// (keys keep their insertion order, so a summary reads in the order it was built).
//
// Contract:
//  * json_line(j) is valid JSON (RFC 8259) on one line, no trailing newline. Non-finite numbers,
//    which JSON cannot carry, are written as null (nlohmann's serializer does so); invalid UTF-8
//    in strings is replaced by U+FFFD rather than thrown.
//  * write_json_line(f, j) writes json_line(j) + '\n' and flushes; it returns false when the
//    write or the flush failed (errno as the C library left it), so a summary on a full disk is
//    an error the caller reports, never lost silently.
//  * write_json_file(path, j, err) writes the same line to path (truncating), checks every
//    write, flush and close, and says why in err (one line) when it fails.
#pragma once

#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

namespace tether {

using Json = nlohmann::ordered_json;

std::string json_line(const Json& j);
bool write_json_line(std::FILE* f, const Json& j);
bool write_json_file(const std::string& path, const Json& j, std::string& err);

}  // namespace tether
