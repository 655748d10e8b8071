#include "odil/sim/mjcf_fragment.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>
#include <vector>

namespace odil::sim {
namespace {

const std::set<std::string>& AllowedElements() {
  static const std::set<std::string> allowed = {"body",     "geom",   "site", "joint",
                                                "inertial", "camera", "light"};
  return allowed;
}

// A cursor over the fragment that knows its line.
class Cursor {
 public:
  explicit Cursor(const std::string& text) : text_(text) {}
  bool done() const { return i_ >= text_.size(); }
  char peek(std::size_t ahead = 0) const {
    return i_ + ahead < text_.size() ? text_[i_ + ahead] : '\0';
  }
  char next() {
    const char c = text_[i_++];
    if (c == '\n') ++line_;
    return c;
  }
  bool StartsWith(const char* s) const {
    return text_.compare(i_, std::char_traits<char>::length(s), s) == 0;
  }
  int line() const { return line_; }

 private:
  const std::string& text_;
  std::size_t i_ = 0;
  int line_ = 1;
};

std::string At(int line, const std::string& what) {
  return "line " + std::to_string(line) + ": " + what;
}

// At an opening quote: reads up to the matching one into *value; false if it never comes.
bool ReadQuoted(Cursor& c, std::string* value) {
  const char quote = c.next();
  while (!c.done() && c.peek() != quote) *value += c.next();
  if (c.done()) return false;
  c.next();
  return true;
}

std::string ValueNeverClosed(int line, char quote) {
  return At(line, "attribute value never closed (" + std::string(1, quote) + ")");
}

// Every number of a geom's size attribute within (0, max].
std::string CheckSizes(const std::string& value, int line) {
  std::istringstream in(value);
  std::string token;
  while (in >> token) {
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (*end != '\0' || !(v > 0.0) || v > kMaxFragmentGeomSizeM) {
      std::ostringstream os;
      os << "geom size '" << value << "': every value must be a number in (0, "
         << kMaxFragmentGeomSizeM << "] m (MuJoCo sizes are half-lengths and radii)";
      return At(line, os.str());
    }
  }
  return "";
}

// A geom's fromto: six finite numbers, the segment at most twice the size bound long (its
// half-length is the geom's size along the segment, which size then leaves out).
std::string CheckFromTo(const std::string& value, int line) {
  std::istringstream in(value);
  std::vector<double> v;
  std::string token;
  bool numbers = true;
  while (in >> token) {
    char* end = nullptr;
    v.push_back(std::strtod(token.c_str(), &end));
    numbers = numbers && *end == '\0' && std::isfinite(v.back());
  }
  std::ostringstream os;
  if (!numbers || v.size() != 6) {
    os << "geom fromto '" << value << "': expected six numbers (two points, m)";
    return At(line, os.str());
  }
  const double length_m = std::sqrt((v[3] - v[0]) * (v[3] - v[0]) + (v[4] - v[1]) * (v[4] - v[1]) +
                                    (v[5] - v[2]) * (v[5] - v[2]));
  if (length_m > 2.0 * kMaxFragmentGeomSizeM) {
    os << "geom fromto '" << value << "': the segment is " << length_m << " m long; at most "
       << 2.0 * kMaxFragmentGeomSizeM << " m (a half-length of " << kMaxFragmentGeomSizeM
       << " m, as for size)";
    return At(line, os.str());
  }
  return "";
}

}  // namespace

std::string CheckMjcfFragment(const std::string& fragment) {
  Cursor c(fragment);
  std::vector<std::pair<std::string, int>> open;  // Element names and their lines.
  while (!c.done()) {
    if (std::isspace(static_cast<unsigned char>(c.peek()))) {
      c.next();
      continue;
    }
    if (c.peek() != '<') {
      return At(c.line(), "text outside an element ('" + std::string(1, c.peek()) +
                              "...'); a fragment holds elements only");
    }
    const int tag_line = c.line();
    if (c.StartsWith("<!--")) {
      while (!c.done() && !c.StartsWith("-->")) c.next();
      if (c.done()) return At(tag_line, "comment never closed (no -->)");
      for (int k = 0; k < 3; ++k) c.next();
      continue;
    }
    c.next();  // '<'
    const bool closing = c.peek() == '/';
    if (closing) c.next();
    if (c.peek() == '?' || c.peek() == '!') {
      return At(tag_line, "declarations and processing instructions (<?, <!) are not allowed");
    }
    std::string name;
    while (!c.done() && (std::isalnum(static_cast<unsigned char>(c.peek())) || c.peek() == '_')) {
      name += c.next();
    }
    if (name.empty()) return At(tag_line, "a '<' that starts no element");
    if (AllowedElements().count(name) == 0) {
      return At(tag_line, "<" + name +
                              "> is not allowed in an object fragment (allowed: body, geom, "
                              "site, joint, inertial, camera, light)");
    }
    // Attributes up to '>' or '/>', with quoted values (which may hold '>').
    bool self_closing = false;
    std::string size_value, fromto_value;
    bool ended = false;
    while (!c.done()) {
      const char ch = c.peek();
      if (ch == '"' || ch == '\'') {
        std::string ignored;
        if (!ReadQuoted(c, &ignored)) return ValueNeverClosed(tag_line, ch);
        continue;
      }
      if (ch == '/' && c.peek(1) == '>') {
        self_closing = true;
        c.next();
        c.next();
        ended = true;
        break;
      }
      if (ch == '>') {
        c.next();
        ended = true;
        break;
      }
      // An attribute name: remember geom's size value.
      if (std::isalpha(static_cast<unsigned char>(ch))) {
        std::string attribute;
        while (!c.done() &&
               (std::isalnum(static_cast<unsigned char>(c.peek())) || c.peek() == '_')) {
          attribute += c.next();
        }
        while (std::isspace(static_cast<unsigned char>(c.peek()))) c.next();
        if (c.peek() == '=') {
          c.next();
          while (std::isspace(static_cast<unsigned char>(c.peek()))) c.next();
          const char q = c.peek();
          if (q != '"' && q != '\'')
            return At(tag_line, "attribute " + attribute + " without a quoted value");
          std::string value;
          if (!ReadQuoted(c, &value)) return ValueNeverClosed(tag_line, q);
          if (name == "geom" && attribute == "size") size_value = value;
          if (name == "geom" && attribute == "fromto") fromto_value = value;
        }
        continue;
      }
      c.next();
    }
    if (!ended) return At(tag_line, "<" + name + " never closed (no >)");
    if (closing) {
      if (open.empty()) {
        return At(tag_line, "</" + name + "> closes an element the fragment did not open");
      }
      if (open.back().first != name) {
        return At(tag_line, "</" + name + "> closes <" + open.back().first + "> of line " +
                                std::to_string(open.back().second));
      }
      open.pop_back();
      continue;
    }
    if (!size_value.empty()) {
      const std::string problem = CheckSizes(size_value, tag_line);
      if (!problem.empty()) return problem;
    }
    if (!fromto_value.empty()) {
      const std::string problem = CheckFromTo(fromto_value, tag_line);
      if (!problem.empty()) return problem;
    }
    if (!self_closing) open.emplace_back(name, tag_line);
  }
  if (!open.empty()) {
    return At(open.back().second, "<" + open.back().first + "> is never closed");
  }
  return "";
}

}  // namespace odil::sim
