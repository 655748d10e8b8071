#include "bench_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "odil/geometry/check.h"

namespace odil::app {

using nlohmann::json;

namespace {

bool IsNumeric(const BenchValue& v) {
  return std::holds_alternative<double>(v) || std::holds_alternative<std::int64_t>(v);
}

std::string FormatCell(const BenchValue& v, int precision) {
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  if (const auto* i = std::get_if<std::int64_t>(&v)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&v)) {
    if (!std::isfinite(*d)) return "-";
    char buffer[64];
    std::snprintf(buffer, sizeof(buffer), "%.*f", std::max(0, precision), *d);
    return buffer;
  }
  return "-";
}

json CellToJson(const BenchValue& v) {
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  if (const auto* i = std::get_if<std::int64_t>(&v)) return *i;
  if (const auto* d = std::get_if<double>(&v)) return std::isfinite(*d) ? json(*d) : json(nullptr);
  return nullptr;
}

std::string Header(const BenchColumn& c) {
  return c.unit.empty() ? c.name : c.name + " (" + c.unit + ")";
}

std::string Pad(const std::string& s, std::size_t width, bool right) {
  // Widths count bytes; headers and cells are ASCII by convention.
  if (s.size() >= width) return s;
  const std::string fill(width - s.size(), ' ');
  return right ? fill + s : s + fill;
}

std::string ReadFirstLine(const char* path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return line;
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error(path + ": cannot write");
}

}  // namespace

BenchTable::BenchTable(std::string title, std::vector<BenchColumn> columns)
    : title_(std::move(title)), columns_(std::move(columns)) {
  ODIL_CHECK(!columns_.empty(), "BenchTable needs at least one column");
}

void BenchTable::AddRow(std::vector<BenchValue> cells) {
  ODIL_CHECK(cells.size() == columns_.size(), "BenchTable::AddRow: one cell per column");
  rows_.push_back(std::move(cells));
}

void BenchTable::AddNote(std::string note) { notes_.push_back(std::move(note)); }

void BenchTable::SetCommand(std::string command) { command_ = std::move(command); }

void BenchTable::SetMeta(const std::string& key, json value) { meta_[key] = std::move(value); }

std::string BenchTable::ToMarkdown() const {
  const std::size_t n = columns_.size();
  // A column is right-aligned when every non-empty cell in it is a number.
  std::vector<bool> right(n, true);
  std::vector<std::size_t> width(n, 3);
  std::vector<std::vector<std::string>> text;
  for (std::size_t c = 0; c < n; ++c) width[c] = std::max(width[c], Header(columns_[c]).size());
  for (const auto& row : rows_) {
    std::vector<std::string> cells;
    for (std::size_t c = 0; c < n; ++c) {
      if (!std::holds_alternative<std::monostate>(row[c]) && !IsNumeric(row[c])) right[c] = false;
      cells.push_back(FormatCell(row[c], columns_[c].precision));
      width[c] = std::max(width[c], cells.back().size());
    }
    text.push_back(std::move(cells));
  }
  std::ostringstream os;
  os << "## " << title_ << "\n\n";
  if (!command_.empty()) os << "Command: `" << command_ << "`\n\n";
  os << "|";
  for (std::size_t c = 0; c < n; ++c)
    os << " " << Pad(Header(columns_[c]), width[c], false) << " |";
  os << "\n|";
  for (std::size_t c = 0; c < n; ++c) {
    os << (right[c] ? " " + std::string(width[c] - 1, '-') + ":"
                    : " :" + std::string(width[c] - 1, '-'))
       << " |";
  }
  os << "\n";
  for (const auto& cells : text) {
    os << "|";
    for (std::size_t c = 0; c < n; ++c) os << " " << Pad(cells[c], width[c], right[c]) << " |";
    os << "\n";
  }
  if (!notes_.empty()) {
    os << "\n";
    for (const std::string& note : notes_) os << "- " << note << "\n";
  }
  return os.str();
}

json BenchTable::ToJson() const {
  json columns = json::array();
  for (const BenchColumn& c : columns_) columns.push_back({{"name", c.name}, {"unit", c.unit}});
  json rows = json::array();
  for (const auto& row : rows_) {
    json r = json::object();
    for (std::size_t c = 0; c < columns_.size(); ++c) r[columns_[c].name] = CellToJson(row[c]);
    rows.push_back(std::move(r));
  }
  return {{"title", title_}, {"command", command_}, {"columns", columns},
          {"rows", rows},    {"notes", notes_},     {"meta", meta_}};
}

std::string ShellJoin(const std::vector<std::string>& args) {
  std::string out;
  for (const std::string& a : args) {
    if (!out.empty()) out += ' ';
    const bool plain = !a.empty() && a.find_first_not_of(
                                         "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                         "0123456789-_./=:,+@%") == std::string::npos;
    if (plain) {
      out += a;
      continue;
    }
    out += '\'';
    for (char ch : a) {
      if (ch == '\'') {
        out += "'\\''";
      } else {
        out += ch;
      }
    }
    out += '\'';
  }
  return out;
}

report::Table ToHtmlTable(const BenchTable& table) {
  report::Table t;
  for (const BenchColumn& c : table.columns()) t.header.push_back(Header(c));
  for (const std::vector<BenchValue>& row : table.rows()) {
    std::vector<std::string> cells;
    for (std::size_t i = 0; i < row.size(); ++i) {
      cells.push_back(FormatCell(row[i], table.columns()[i].precision));
    }
    t.rows.push_back(cells);
  }
  t.caption = table.title();
  return t;
}

report::HtmlReport BenchHtmlReport(const std::string& title, const std::vector<BenchTable>& tables) {
  report::HtmlReport html(title);
  for (const BenchTable& t : tables) {
    html.AddHeading(t.title());
    if (!t.command().empty()) html.AddParagraph("Command: " + t.command());
    html.AddTable(ToHtmlTable(t));
    for (const std::string& note : t.notes()) html.AddParagraph(note);
  }
  html.AddLinks({{"results.md", "results.md"}, {"results.json", "results.json"}});
  return html;
}

void WriteBenchResults(const std::vector<BenchTable>& tables, const config::OutputDir& out) {
  std::string markdown;
  json list = json::array();
  for (const BenchTable& t : tables) {
    if (!markdown.empty()) markdown += "\n";
    markdown += t.ToMarkdown();
    list.push_back(t.ToJson());
  }
  WriteFile(out.Path("results.md"), markdown);
  WriteFile(out.Path("results.json"),
            json{{"format", "odil.bench"}, {"version", 1}, {"tables", list}}.dump(2) + "\n");
  BenchHtmlReport(tables.empty() ? "odil bench" : "odil bench: " + tables.front().title(), tables)
      .Write(out.Path("report.html"));
}

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const double rank = std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(values.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  const double f = rank - static_cast<double>(lo);
  return values[lo] + f * (values[hi] - values[lo]);
}

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const std::size_t colon = line.find(':');
      if (colon != std::string::npos) {
        const std::size_t start = line.find_first_not_of(' ', colon + 1);
        return start == std::string::npos ? "" : line.substr(start);
      }
    }
  }
  return "";
}

std::string LoadAverage() {
  const std::string line = ReadFirstLine("/proc/loadavg");
  // "0.52 0.58 0.59 1/467 12345": the three averages.
  std::istringstream is(line);
  std::string a, b, c;
  is >> a >> b >> c;
  return a.empty() ? "" : a + " " + b + " " + c;
}

std::string MethodLabel(const std::string& method) {
  if (method == "odil") return "ODIL";
  if (method == "fgr_icp") return "FGR+ICP";
  if (method == "dinobot") return "DINOBot";
  if (method == "robotap") return "RoboTAP";
  return method;
}

}  // namespace odil::app
