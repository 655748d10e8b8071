#include "odil/report/encoding.h"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace odil::report {
namespace {

std::vector<std::uint8_t> Bytes(const std::string& s) { return {s.begin(), s.end()}; }

TEST(HtmlEscape, EscapesEveryMarkupCharacter) {
  EXPECT_EQ(HtmlEscape("a < b && c > \"d\" 'e'"),
            "a &lt; b &amp;&amp; c &gt; &quot;d&quot; &#39;e&#39;");
  EXPECT_EQ(HtmlEscape("<script>alert(1)</script>"), "&lt;script&gt;alert(1)&lt;/script&gt;");
  // Already-escaped text is escaped again (the input is text, not HTML).
  EXPECT_EQ(HtmlEscape("&amp;"), "&amp;amp;");
  EXPECT_EQ(HtmlEscape("plain text, 3.5 mm, \xc2\xb0"), "plain text, 3.5 mm, \xc2\xb0");
  EXPECT_EQ(HtmlEscape(""), "");
}

// The test vectors of RFC 4648, section 10.
TEST(Base64, MatchesRfc4648Vectors) {
  const std::vector<std::pair<std::string, std::string>> vectors = {{"", ""},
                                                                    {"f", "Zg=="},
                                                                    {"fo", "Zm8="},
                                                                    {"foo", "Zm9v"},
                                                                    {"foob", "Zm9vYg=="},
                                                                    {"fooba", "Zm9vYmE="},
                                                                    {"foobar", "Zm9vYmFy"}};
  for (const auto& [plain, encoded] : vectors) {
    EXPECT_EQ(Base64Encode(Bytes(plain)), encoded) << plain;
    EXPECT_EQ(Base64Decode(encoded), Bytes(plain)) << encoded;
  }
}

TEST(Base64, RoundTripsRandomBytesOfEveryLengthRemainder) {
  constexpr unsigned kSeed = 20240611;
  std::mt19937 rng(kSeed);
  std::uniform_int_distribution<int> byte(0, 255);
  for (std::size_t n = 0; n < 200; ++n) {
    std::vector<std::uint8_t> data(n);
    for (auto& b : data) b = static_cast<std::uint8_t>(byte(rng));
    const std::string encoded = Base64Encode(data);
    EXPECT_EQ(encoded.size(), (n + 2) / 3 * 4);
    EXPECT_EQ(Base64Decode(encoded), data) << "length " << n << ", seed " << kSeed;
  }
  // Every byte value, so every alphabet character (including '+' and '/') is exercised.
  std::vector<std::uint8_t> all(256);
  for (int i = 0; i < 256; ++i) all[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i);
  const std::string encoded = Base64Encode(all);
  EXPECT_NE(encoded.find('+'), std::string::npos);
  EXPECT_NE(encoded.find('/'), std::string::npos);
  EXPECT_EQ(Base64Decode(encoded), all);
}

TEST(Base64, DecodeRejectsMalformedInput) {
  EXPECT_THROW(Base64Decode("Zm9"), std::invalid_argument);       // Length not a multiple of 4.
  EXPECT_THROW(Base64Decode("Zm9*"), std::invalid_argument);      // Outside the alphabet.
  EXPECT_THROW(Base64Decode("Zg==Zm9v"), std::invalid_argument);  // Padding before the end.
  EXPECT_THROW(Base64Decode("Z==="), std::invalid_argument);      // Too much padding.
  EXPECT_THROW(Base64Decode("Zm=v"), std::invalid_argument);      // Data after padding.
  try {
    Base64Decode("Zm9v Zm9");
    ADD_FAILURE() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("position 4"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace odil::report
