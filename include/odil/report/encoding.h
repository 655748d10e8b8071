#pragma once
// Text and binary encodings for self-contained HTML reports: HTML escaping (every piece of text a
// report shows goes through it, so a failure reason such as "IK <timeout> & retry" cannot break
// the page) and base64 (images are embedded as data: URIs so a report works offline, with no
// side files to lose).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace odil::report {

/// Escapes & < > " ' as character references. The result is safe both as element text and
/// inside a double- or single-quoted attribute value.
std::string HtmlEscape(std::string_view text);

/// Standard base64 (RFC 4648 alphabet, '=' padding, no line breaks).
std::string Base64Encode(const std::uint8_t* data, std::size_t size);
std::string Base64Encode(const std::vector<std::uint8_t>& bytes);

/// Inverse of Base64Encode. Strict: throws std::invalid_argument naming the offending position
/// for a character outside the alphabet, a length that is not a multiple of 4, or misplaced
/// padding (a corrupted embedded image should be reported, not silently truncated).
std::vector<std::uint8_t> Base64Decode(std::string_view text);

}  // namespace odil::report
