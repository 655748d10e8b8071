#pragma once
// Comma-separated list options (`--tasks a,b --tasks c`): CLI11 gives one string per
// occurrence, the benchmarks take the union of their comma-separated parts, empty parts dropped.

#include <sstream>
#include <string>
#include <vector>

namespace odil::app {

inline std::vector<std::string> SplitList(const std::vector<std::string>& items) {
  std::vector<std::string> out;
  for (const std::string& item : items) {
    std::stringstream ss(item);
    for (std::string part; std::getline(ss, part, ',');) {
      if (!part.empty()) out.push_back(part);
    }
  }
  return out;
}

/// "a,b,c": the inverse of SplitList for one option value.
inline std::string JoinList(const std::vector<std::string>& parts) {
  std::string out;
  for (const std::string& part : parts) out += (out.empty() ? "" : ",") + part;
  return out;
}

}  // namespace odil::app
