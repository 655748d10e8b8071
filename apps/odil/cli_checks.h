#pragma once
// Checks of numeric command-line values that CLI11's own validators state poorly or not at all.

#include <CLI/CLI.hpp>

#include <cctype>
#include <string>

namespace odil::app {

/// A seed: an unsigned 64-bit integer. CLI11 converts "-1" to 2^64 - 1 without a word; this
/// refuses a sign and anything that is not digits, naming the value.
inline CLI::Validator SeedCheck() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        if (text.empty()) return "a seed is an integer >= 0, got ''";
        for (char c : text) {
          if (!std::isdigit(static_cast<unsigned char>(c))) {
            return "a seed is an integer >= 0 (0 to 18446744073709551615), got '" + text + "'";
          }
        }
        if (text.size() > 20 || (text.size() == 20 && text > "18446744073709551615")) {
          return "a seed is at most 18446744073709551615, got '" + text + "'";
        }
        return "";
      },
      "SEED >= 0");
}

}  // namespace odil::app
