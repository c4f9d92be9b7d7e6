// bench --report: the suites' rows into a folder, then the plots and pages from them.
#include "ls/bench/report.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "clock.h"
#include "ls/bench/error.h"

extern char** environ;

namespace ls::bench {
namespace {

namespace fs = std::filesystem;

// While alive, the process's stdout (fd 1) goes to a file: the suites print their tables with
// printf, and the report keeps them in DIR instead of the terminal.
class StdoutToFile {
 public:
  explicit StdoutToFile(const fs::path& path) {
    std::fflush(stdout);
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw BenchError(path.string() + ": cannot open for writing");
    saved_ = ::dup(STDOUT_FILENO);
    ::dup2(fd, STDOUT_FILENO);
    ::close(fd);
  }
  ~StdoutToFile() {
    std::fflush(stdout);
    if (saved_ >= 0) {
      ::dup2(saved_, STDOUT_FILENO);
      ::close(saved_);
    }
  }
  StdoutToFile(const StdoutToFile&) = delete;
  StdoutToFile& operator=(const StdoutToFile&) = delete;

 private:
  int saved_ = -1;
};

// The suites log every map at info level; the report prints one line per suite instead.
class QuietLogs {
 public:
  QuietLogs() : level_(spdlog::get_level()) { spdlog::set_level(spdlog::level::warn); }
  ~QuietLogs() { spdlog::set_level(level_); }
  QuietLogs(const QuietLogs&) = delete;
  QuietLogs& operator=(const QuietLogs&) = delete;

 private:
  spdlog::level::level_enum level_;
};

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

std::string columnName(const std::string& header) {
  std::string out;
  bool gap = false;
  for (char ch : header) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c)) {
      if (gap && !out.empty()) out += '_';
      out += static_cast<char>(std::tolower(c));
      gap = false;
    } else {
      gap = true;
    }
  }
  return out;
}

std::vector<std::string> pipeCells(const std::string& line) {
  std::string s = trim(line);
  if (!s.empty() && s.front() == '|') s.erase(0, 1);
  if (!s.empty() && s.back() == '|') s.pop_back();
  std::vector<std::string> cells;
  std::stringstream ss(s);
  std::string cell;
  while (std::getline(ss, cell, '|')) cells.push_back(trim(cell));
  if (!s.empty() && s.back() == '|') cells.emplace_back();
  return cells;
}

bool isSeparator(const std::vector<std::string>& cells) {
  if (cells.empty()) return false;
  for (const std::string& c : cells) {
    if (c.empty() || c.find_first_not_of("-:") != std::string::npos) return false;
  }
  return true;
}

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::vector<std::string> csvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cur += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cur += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

int indexOf(const std::vector<std::string>& v, const std::string& name) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (v[i] == name) return static_cast<int>(i);
  }
  return -1;
}

// A child process with stdout and stderr to files, killed after timeoutS. Its exit status, or
// -1 when it could not start, -2 when it was killed for time.
int runProcess(const std::vector<std::string>& args, const fs::path& out, const fs::path& err,
               double timeoutS) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<long long>(timeoutS * 1e3));
  int status = 0;
  while (true) {
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (done < 0) return -1;
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -2;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string lastLine(const std::string& text) {
  std::string t = trim(text);
  const std::size_t nl = t.rfind('\n');
  return nl == std::string::npos ? t : t.substr(nl + 1);
}

fs::path selfDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path(".") : exe.parent_path();
}

fs::path reportScript(const ReportOptions& o) {
  if (!o.script.empty()) return o.script;
  const fs::path source = LS_REPORT_SCRIPT;
  if (fs::exists(source)) return source;
  return selfDir().parent_path() / "share" / "lightstream" / "make_report.py";
}

// Merges the core suite's per-pattern CSV files into one table: a `pattern` column where the
// suite has none, and `frame_us` (the whole per-frame path) from its Markdown table where its
// CSV has none and the table's rows are the CSV's rows in order.
TextTable mergeCore(const std::vector<std::pair<std::string, fs::path>>& runs) {
  TextTable merged;
  for (const auto& [pattern, csvPath] : runs) {
    TextTable t = readCsv(csvPath);
    fs::path md = csvPath;
    md.replace_extension(".md");
    const std::vector<TextTable> tables = markdownTables(readText(md));
    if (indexOf(t.columns, "frame_us") < 0 && !tables.empty()) {
      const TextTable& m = tables.front();
      const int frame = indexOf(m.columns, "whole_frame_us");
      const int mMap = indexOf(m.columns, "map"), mMethod = indexOf(m.columns, "method");
      const int cMap = indexOf(t.columns, "map"), cMethod = indexOf(t.columns, "method");
      bool aligned = frame >= 0 && m.rows.size() == t.rows.size() && mMap >= 0 && cMap >= 0 &&
                     mMethod >= 0 && cMethod >= 0;
      for (std::size_t i = 0; aligned && i < t.rows.size(); ++i) {
        aligned = m.rows[i].size() == m.columns.size() && t.rows[i].size() == t.columns.size() &&
                  m.rows[i][static_cast<std::size_t>(mMap)] == t.rows[i][static_cast<std::size_t>(cMap)] &&
                  m.rows[i][static_cast<std::size_t>(mMethod)] == t.rows[i][static_cast<std::size_t>(cMethod)];
      }
      if (aligned) {
        t.columns.push_back("frame_us");
        for (std::size_t i = 0; i < t.rows.size(); ++i) {
          t.rows[i].push_back(m.rows[i][static_cast<std::size_t>(frame)]);
        }
      }
    }
    if (indexOf(t.columns, "pattern") < 0) {
      t.columns.push_back("pattern");
      for (auto& row : t.rows) row.push_back(pattern);
    }
    if (merged.columns.empty()) {
      merged.columns = t.columns;
    }
    // Columns by name, in the first run's order (a column a later run lacks stays empty).
    for (const auto& row : t.rows) {
      std::vector<std::string> out(merged.columns.size());
      for (std::size_t c = 0; c < merged.columns.size(); ++c) {
        const int k = indexOf(t.columns, merged.columns[c]);
        if (k >= 0 && static_cast<std::size_t>(k) < row.size()) out[c] = row[static_cast<std::size_t>(k)];
      }
      merged.rows.push_back(std::move(out));
    }
  }
  return merged;
}

struct Timer {
  double t0 = nowSeconds();
  double seconds() const { return nowSeconds() - t0; }
};

}  // namespace

std::vector<TextTable> markdownTables(const std::string& text) {
  std::vector<TextTable> tables;
  std::stringstream ss(text);
  std::string line, previous;
  TextTable* open = nullptr;
  while (std::getline(ss, line)) {
    const std::string t = trim(line);
    if (t.empty() || t.front() != '|') {
      open = nullptr;
      previous = t;
      continue;
    }
    const std::vector<std::string> cells = pipeCells(t);
    if (!open && isSeparator(cells) && !previous.empty() && previous.front() == '|') {
      tables.emplace_back();
      open = &tables.back();
      for (const std::string& h : pipeCells(previous)) open->columns.push_back(columnName(h));
    } else if (open) {
      open->rows.push_back(cells);
    }
    previous = t;
  }
  return tables;
}

void writeCsv(const TextTable& table, const fs::path& path) {
  std::ofstream csv(path);
  if (!csv) throw BenchError(path.string() + ": cannot open for writing");
  for (std::size_t c = 0; c < table.columns.size(); ++c) {
    csv << (c ? "," : "") << csvField(table.columns[c]);
  }
  csv << '\n';
  for (const auto& row : table.rows) {
    for (std::size_t c = 0; c < row.size(); ++c) csv << (c ? "," : "") << csvField(row[c]);
    csv << '\n';
  }
}

TextTable readCsv(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw BenchError(path.string() + ": cannot read");
  TextTable t;
  std::string line;
  if (std::getline(in, line)) t.columns = csvLine(line);
  while (std::getline(in, line)) {
    if (!trim(line).empty()) t.rows.push_back(csvLine(line));
  }
  return t;
}

void runReport(const ReportOptions& o, ReportSuites s) {
  if (!s.core) throw BenchError("report: no core suite");
  std::error_code ec;
  fs::create_directories(o.dir, ec);
  if (ec || !fs::is_directory(o.dir)) {
    throw BenchError(o.dir.string() + ": cannot create the report folder" +
                    (ec ? ": " + ec.message() : std::string()));
  }
  // What the last step needs is checked before the suites run (minutes, without --quick).
  if (!o.renderCsv.empty() && !fs::is_regular_file(o.renderCsv)) {
    throw BenchError(o.renderCsv.string() + ": no such file (--render-csv)");
  }
  const fs::path script = reportScript(o);
  if (!fs::exists(script)) throw BenchError(script.string() + ": report generator not found");
  if (::access(o.python.c_str(), X_OK) != 0) {
    throw BenchError(o.python + " not found: the report needs Debian's python3 and "
                    "python3-matplotlib");
  }
  const fs::path bundled = fs::path(LS_DATA_DIR) / "hdri";
  const Timer total;
  nlohmann::json info;
  info["quick"] = o.quick;
  info["suites"] = nlohmann::json::array();
  auto done = [&](const std::string& suite, const Timer& t, std::size_t rows,
                  const std::string& what) {
    spdlog::info("report: {:<9} {:>5} rows  {:6.1f} s  {}", suite, rows, t.seconds(), what);
    info["suites"].push_back({{"suite", suite}, {"rows", rows}, {"seconds", t.seconds()},
                              {"what", what}});
  };

  // 1. Core: methods x N on each map, once per pattern.
  {
    const Timer t;
    CoreRun run;
    if (o.quick) {
      if (s.maps.empty()) {
        run.maps = {(bundled / "park.exr").string(), (bundled / "studio.exr").string()};
      }
      run.counts = {8, 72, 256};
      run.repeats = 3;
    }
    std::vector<std::pair<std::string, fs::path>> runs;
    for (Pattern p : o.patterns) {
      const std::string pattern(patternName(p));
      run.pattern = p;
      run.csv = o.dir / ("core-" + pattern + ".csv");
      fs::path md = run.csv;
      md.replace_extension(".md");
      {
        const QuietLogs quiet;
        const StdoutToFile capture(md);
        s.core(run);
      }
      runs.emplace_back(pattern, run.csv);
    }
    const TextTable core = mergeCore(runs);
    writeCsv(core, o.dir / "core.csv");
    done("core", t, core.rows.size(),
         std::to_string(o.patterns.size()) + " patterns -> core.csv");
  }

  // 2. Temporal: flicker, error and latency per filter.
  {
    const Timer t;
    TemporalBenchOptions tb = s.temporal;
    tb.polar = s.polar;
    if (tb.maps.empty()) {
      tb.maps = s.maps.empty() ? std::vector<std::string>{(bundled / "park.exr").string()}
                               : std::vector<std::string>{s.maps.front()};
    }
    if (o.quick) {
      tb.sequences = {AnimationKind::Rotate, AnimationKind::SeamSun};
      tb.frames = 12;
      tb.counts = {16, 72};
      tb.methods = {Method::Havran};
      tb.clusterBudget = 0;
    }
    const fs::path md = o.dir / "temporal.md";
    {
      const QuietLogs quiet;
      const StdoutToFile capture(md);
      runTemporalBench(tb);
    }
    const std::vector<TextTable> tables = markdownTables(readText(md));
    if (tables.empty()) throw BenchError(md.string() + ": the temporal suite printed no table");
    writeCsv(tables.front(), o.dir / "temporal.csv");
    done("temporal", t, tables.front().rows.size(),
         std::to_string(tb.maps.size()) + " maps x " + std::to_string(tb.sequences.size()) +
             " sequences -> temporal.csv");
  }

  // 3. Wire: bytes per layer.
  {
    const Timer t;
    WireBenchOptions wb = s.wire;
    wb.polar = s.polar;
    if (wb.maps.empty() && !s.maps.empty()) wb.maps = {s.maps.front()};
    if (o.quick) {
      wb.lights = 648;
      wb.frames = 8;
    }
    std::vector<WireRow> rows;
    {
      const QuietLogs quiet;
      rows = runWireBench(wb);
    }
    writeWireCsv(rows, o.dir / "wire.csv");
    done("wire", t, rows.size(), std::to_string(wb.lights) + " lights -> wire.csv");
  }

  // 4. Extremes.
  {
    const Timer t;
    ExtremesOptions eb = s.extremes;
    eb.polar = s.polar;
    eb.workDir = o.dir / "extremes";
    std::vector<ExtremesRow> rows;
    {
      const QuietLogs quiet;
      rows = runExtremesBench(eb);
    }
    writeExtremesCsv(rows, o.dir / "extremes.csv");
    done("extremes", t, rows.size(), "-> extremes.csv");
  }

  // 5. Render: a given Google Benchmark CSV, or render_bench when it is built beside this
  // executable (not with --quick).
  {
    const Timer t;
    const fs::path csv = o.dir / "render.csv";
    std::string note;
    fs::remove(csv, ec);
    if (!o.renderCsv.empty()) {
      fs::copy_file(o.renderCsv, csv, fs::copy_options::overwrite_existing, ec);
      if (ec) throw BenchError(o.renderCsv.string() + ": cannot copy: " + ec.message());
      note = "from " + o.renderCsv.string();
    } else {
      fs::path bench;
      for (const fs::path& p : {selfDir() / "render_bench",
                                selfDir().parent_path() / "bench" / "render" / "render_bench",
                                selfDir().parent_path() / "bench" / "render_bench"}) {
        if (bench.empty() && fs::is_regular_file(p)) bench = p;
      }
      if (bench.empty()) {
        note = "no render benchmark: render_bench is not built beside lightstream-server and no "
               "--render-csv FILE was given";
      } else if (o.quick) {
        note = "render benchmark not run with --quick (pass --render-csv FILE)";
      } else {
        const int rc = runProcess({bench.string(), "--benchmark_format=csv",
                                   "--benchmark_min_time=0.1"},
                                  csv, o.dir / "render.stderr", 900.0);
        if (rc != 0) {
          fs::remove(csv, ec);
          note = "render benchmark failed (" +
                 (rc == -2 ? std::string("over 900 s") : "exit " + std::to_string(rc)) + "): " +
                 lastLine(readText(o.dir / "render.stderr"));
        } else {
          note = "ran " + bench.string();
        }
      }
    }
    info["render"] = {{"csv", fs::exists(csv) ? "render.csv" : ""}, {"note", note}};
    done("render", t, fs::exists(csv) ? 1 : 0, note);
  }

  // 6. The pages and plots.
  const Timer t;
  info["seconds_suites"] = total.seconds();
  {
    std::ofstream out(o.dir / "report.json");
    out << info.dump(2) << '\n';
  }
  ::setenv("MPLBACKEND", "Agg", 1);
  const int rc = runProcess({o.python, script.string(), o.dir.string()}, o.dir / "report.log",
                            o.dir / "report.stderr", 600.0);
  if (rc != 0) {
    throw BenchError("report generator failed (" + std::string(rc == -2 ? "over 600 s" : "exit " + std::to_string(rc)) +
                    "): " + lastLine(readText(o.dir / "report.stderr")) + " (the CSV files are in " +
                    o.dir.string() + ")");
  }
  done("plots", t, 0, (o.dir / "report.html").string());
  spdlog::info("report: {} and {} in {:.1f} s", (o.dir / "report.html").string(),
               (o.dir / "report.md").string(), total.seconds());
}

}  // namespace ls::bench
