#pragma once
// BenchTable: the result table of an `odil bench ...` command, rendered as Markdown (for the
// terminal and results.md) and JSON (results.json, for scripts and the README's numbers), with
// the command line and notes that make it reproducible (STYLE.md: "benchmarks print tables with
// the command that produced them").
//
//   BenchTable table("IK", {{"solver"}, {"success", "%", 1}, {"median", "ms", 3}});
//   table.SetCommand(ShellJoin({"odil", "bench", "kinematics", "--seed", "0"}));
//   table.AddRow({std::string("ours"), 99.9, 0.052});
//   table.AddNote("median over 1000 targets");
//   std::fputs(table.ToMarkdown().c_str(), stdout);
//   config::OutputDir out(dir, force);   // Before the run: fail fast on a non-empty folder.
//   ... run ...
//   WriteBenchResults({table}, out);     // results.md + results.json into the staging folder.
//   out.Commit();
//
// results.json: {"format": "odil.bench", "version": 1, "tables": [table.ToJson(), ...]}, each
// table {"title", "command", "columns": [{"name", "unit"}], "rows": [{column name: value}],
// "notes": [...], "meta": {...}}; empty cells and non-finite numbers are null.

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "odil/config/output_dir.h"
#include "odil/report/html_report.h"

namespace odil::app {

/// One cell: empty, text, a real number (shown with the column's precision) or an integer.
using BenchValue = std::variant<std::monostate, std::string, double, std::int64_t>;

struct BenchColumn {
  BenchColumn(std::string name_, std::string unit_ = "", int precision_ = 3)
      : name(std::move(name_)), unit(std::move(unit_)), precision(precision_) {}
  std::string name;   ///< Header and JSON key, e.g. "median".
  std::string unit;   ///< Shown as "median (ms)" in Markdown; empty for none.
  int precision = 3;  ///< Digits after the decimal point for double cells.
};

class BenchTable {
 public:
  BenchTable(std::string title, std::vector<BenchColumn> columns);

  /// Appends a row; it must have one cell per column (a programmer's bug otherwise).
  void AddRow(std::vector<BenchValue> cells);
  /// A line shown under the table (what was measured, caveats).
  void AddNote(std::string note);
  /// The shell command that reproduces the table.
  void SetCommand(std::string command);
  /// Machine-readable context for results.json (seed, sample counts, options, machine).
  void SetMeta(const std::string& key, nlohmann::json value);

  const std::string& title() const { return title_; }
  const std::vector<BenchColumn>& columns() const { return columns_; }
  const std::vector<std::vector<BenchValue>>& rows() const { return rows_; }
  const std::vector<std::string>& notes() const { return notes_; }
  const std::string& command() const { return command_; }
  const nlohmann::json& meta() const { return meta_; }

  /// "## title", the command, an aligned pipe table (text left, numbers right; empty and
  /// non-finite cells as "-") and the notes as a list.
  std::string ToMarkdown() const;
  nlohmann::json ToJson() const;

 private:
  std::string title_;
  std::vector<BenchColumn> columns_;
  std::vector<std::vector<BenchValue>> rows_;
  std::vector<std::string> notes_;
  std::string command_;
  nlohmann::json meta_ = nlohmann::json::object();
};

/// Joins arguments into one POSIX-shell command line, quoting those that need it.
std::string ShellJoin(const std::vector<std::string>& args);

/// The table for an HTML report, cells formatted as in ToMarkdown().
report::Table ToHtmlTable(const BenchTable& table);

/// A self-contained HTML page of the tables (each with its command and notes).
report::HtmlReport BenchHtmlReport(const std::string& title, const std::vector<BenchTable>& tables);

/// Writes results.md (every table's Markdown), results.json and report.html (the tables as a
/// self-contained page, docs/report.md) into out's staging folder; the caller commits. Throws std::runtime_error naming the file if it cannot be written.
void WriteBenchResults(const std::vector<BenchTable>& tables, const config::OutputDir& out);

/// Percentile p (0..100) of `values` by linear interpolation between order statistics; NaN if
/// empty. Sorts a copy.
double Percentile(std::vector<double> values, double p);

/// A method's name in tables: "odil" -> "ODIL", "fgr_icp" -> "FGR+ICP", "dinobot" ->
/// "DINOBot", "robotap" -> "RoboTAP"; anything else as given.
std::string MethodLabel(const std::string& method);

/// Best-effort description of the machine for the notes: CPU model and load averages (Linux
/// /proc; empty strings elsewhere).
std::string CpuModel();
std::string LoadAverage();

}  // namespace odil::app
