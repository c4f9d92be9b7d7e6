// inspect, export and recover of a take (ls_record's take layer): options only.
#include <cstdio>
#include <memory>
#include <string>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "cmd_record.h"
#include "ls/lightjson/light_json.h"
#include "ls/record/mcap.h"
#include "ls/record/take.h"

namespace ls::cli {
namespace {

struct InspectOptions {
  std::string path;
  std::string format = "text";
  record::InspectOptions inspect;
};

// The old flag --json is rewritten to --format json, with a warning, by main's ls_cli
// CommandLine (Renamed).
void runInspect(InspectOptions& o) {
  Result<record::TakeSummary> s = record::inspectTake(o.path, o.inspect);
  if (!s) failWith(s.status());
  const bool json = o.format == "json";
  std::fputs((json ? record::formatSummaryJson(s.value()) : record::formatSummaryText(s.value())).c_str(), stdout);
  std::fflush(stdout);
  if (s->badChunks > 0) {
    throw UserError(fmt::format("{}: {} damaged chunk{} (their messages are unreadable)", o.path,
                                s->badChunks, s->badChunks == 1 ? "" : "s"));
  }
}

struct ExportOptions {
  std::string path, json;
  record::ExportOptions take;
};

void runExport(ExportOptions& o) {
  Result<record::TakeExport> e = record::exportTake(o.path, o.take);
  if (!e) failWith(e.status());
  for (const std::string& i : e->issues) spdlog::warn("{}: {}", o.path, i);
  for (const std::string& ev : e->events) spdlog::info("{}: {}", o.path, ev);
  std::vector<LightFrame> frames;
  frames.reserve(e->frames.size());
  for (record::ExportedFrame& f : e->frames) {
    frames.push_back({f.sequence, std::move(f.lights), std::move(f.extents)});
  }
  JsonMeta meta;
  meta.set("stream", e->stream)
      .set("source", o.path)
      .set("segments", static_cast<std::int64_t>(e->segments))
      .set("missed", static_cast<std::int64_t>(e->missed));
  if (Status st = writeSequenceJson(o.json, frames, &meta); !st) throw UserError(st.error());
  spdlog::info("exported {} of the take's {} frames of stream '{}' ({} segments) to {}{}",
               frames.size(), e->takeFrames, e->stream, e->segments, o.json,
               e->incomplete > 0 ? fmt::format("; {} not whole at the chosen layers or level (the "
                                               "take starts or ends inside them, or before its "
                                               "first StreamInfo)",
                                               e->incomplete)
                                 : "");
  if (!e->rejections.empty()) spdlog::warn("{}: {}", o.path, e->rejections);
}

struct RecoverOptions {
  std::string in, out;
  bool noZstd = false;
};

void runRecover(RecoverOptions& o) {
  record::McapWriterOptions wo;
  wo.zstd = !o.noZstd;
  wo.library = std::string("lightstream-server ") + LS_VERSION;
  Result<record::RecoverReport> r = record::recover(o.in, o.out, wo);
  if (!r) failWith(r.status());
  for (const record::McapIssue& i : r->issues) spdlog::warn("{}: {}", o.in, i.message);
  spdlog::info("recovered {} messages from {} chunks ({} damaged, {} lost at the end) to {}",
               r->messages, r->chunks, r->badChunks, record::formatBytes(r->lostBytes), o.out);
}

}  // namespace

void addTakeCommands(CLI::App& app) {
  {
    auto o = std::make_shared<InspectOptions>();
    CLI::App* cmd = app.add_subcommand(
        "inspect",
        "Describe a take: duration, frames, rate, gaps, layers, bytes, CRC check (a take "
        "without messages, or with damaged chunks: exit 1)");
    cmd->add_option("take", o->path, "MCAP file")->required();
    cmd->add_option("--format", o->format, "text | json")
        ->capture_default_str()
        ->check(CLI::IsMember({"text", "json"}));
    cmd->add_flag("--quick", o->inspect.quick, "Use the summary only (no CRC check, no gap count)");
    cmd->callback([o] { runInspect(*o); });
  }
  {
    auto o = std::make_shared<ExportOptions>();
    CLI::App* cmd = app.add_subcommand(
        "export", "Write a take's frames as the sample command's sequence JSON (none: exit 1)");
    cmd->add_option("take", o->path, "MCAP file")->required();
    cmd->add_option("--json", o->json, "Output JSON file ({\"frames\": [...]})")->required();
    cmd->add_option("--stream", o->take.stream, "Stream id (default: the take's first)");
    cmd->add_option("--layers", o->take.layers, "Take layers 0..K (default: all)")
        ->check(CLI::Range(0, 1 << 16));
    cmd->add_option("--level", o->take.level, "Take light level K (a take with levels)")
        ->check(CLI::Range(0, 1 << 16));
    cmd->callback([o] { runExport(*o); });
  }
  {
    auto o = std::make_shared<RecoverOptions>();
    CLI::App* cmd = app.add_subcommand(
        "recover", "Rebuild a truncated or unclosed take from its whole chunks");
    cmd->add_option("broken", o->in, "MCAP file to read")->required();
    cmd->add_option("-o,--out", o->out, "MCAP file to write")->required();
    cmd->add_flag("--no-zstd", o->noZstd, "Store chunks uncompressed");
    cmd->callback([o] { runRecover(*o); });
  }
}

}  // namespace ls::cli
