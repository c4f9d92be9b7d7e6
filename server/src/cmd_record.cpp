// `record`: a stream from the network (a server or relay) to a take (ls_record's Recorder).
// This file wires options only; the play and take commands are in cmd_play.cpp / cmd_take.cpp.
#include <chrono>
#include <memory>
#include <string>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "cmd_record.h"
#include "net_cli.h"
#include "ls/net/context.h"
#include "ls/net/subscriber.h"
#include "ls/record/recorder.h"
#include "ls/sysd/notifier.h"

namespace ls::cli {

void failWith(const Error& error) { throw UserError(error.message); }

namespace {

struct RecordOptions {
  record::RecorderOptions recorder;
  std::string connect;
  bool noZstd = false;
  int highWaterMark = 1'000'000;
  std::string clientKey, serverKey;  // CURVE: this recorder's key file, the server's .pub
};

void runRecord(RecordOptions& o) {
  o.recorder.zstd = !o.noZstd;
  o.recorder.source = o.connect;
  o.recorder.library = std::string("lightstream-server ") + LS_VERSION;
  Result<record::Recorder> recorder = record::Recorder::make(o.recorder);
  if (!recorder) failWith(recorder.status());
  net::SubscriberOptions so;
  so.receiveHighWaterMark = o.highWaterMark;  // the recorder's link does not drop
  so.curve = clientCurve(o.clientKey, o.serverKey);
  net::Context context;  // outlives the subscriber (declared before it)
  Result<std::unique_ptr<net::Subscriber>> sub = net::Subscriber::connect(context, o.connect, so);
  if (!sub) throw UserError(sub.error());
  net::Subscriber& s = *sub.value();
  for (const std::string& t : recorder->topics()) {
    if (Status st = s.subscribe(t); !st) throw UserError(st.error());
  }
  // systemd (deploy/systemd): READY once the file is open, WATCHDOG from the loop, STOPPING.
  sysd::Notifier sd;
  if (sd.enabled() || sd.unsupported()) spdlog::info("{}", sd.describe());
  bool ready = false;
  record::RecorderHooks hooks;
  hooks.receive = [&s](std::chrono::milliseconds timeout, record::IncomingMessage& m) {
    std::optional<net::Message> got = s.receive(timeout);
    if (!got) return false;
    m.topic = std::move(got->topic);
    m.payload = std::move(got->payload);
    return true;
  };
  hooks.onOpen = [&](const std::filesystem::path& path) {
    if (!ready) sd.notifyReady("recording " + o.connect + " to " + path.string());
    else sd.notifyStatus("recording " + o.connect + " to " + path.string());
    ready = true;
  };
  hooks.onLoop = [&sd] { sd.notifyWatchdog(); };
  hooks.onStopping = [&sd] { sd.notifyStopping(); };
  if (Result<record::RecordReport> r = recorder->run(hooks, stopRequested()); !r) failWith(r.status());
}

}  // namespace

void addRecordCommands(CLI::App& app) {
  {
    auto o = std::make_shared<RecordOptions>();
    record::RecorderOptions& r = o->recorder;
    CLI::App* cmd = app.add_subcommand(
        "record",
        "Record a light stream (live or relayed) to MCAP. Nothing received: exit 1 and no file "
        "is left; messages but no frame: exit 1, the file is kept");
    cmd->add_option("--connect", o->connect, "ZeroMQ endpoint of a server or relay")->required();
    cmd->add_option("-o,--out", r.out, "MCAP file to write")->required();
    cmd->add_option("--stream", r.stream, "Stream id")->capture_default_str();
    CLI::Option* layers =
        cmd->add_option("--layers", r.layers, "Record layers 0..K only (default: every topic)")
            ->check(CLI::Range(0, 1 << 16));
    cmd->add_option("--level", r.level,
                    "Record light level K only (a `serve --weights cells` stream; default: every "
                    "topic)")
        ->check(CLI::Range(0, 1 << 16))
        ->excludes(layers);
    cmd->add_option("--duration", r.durationS, "Stop after this many seconds (0: until SIGINT)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    cmd->add_flag("--no-zstd", o->noZstd, "Store chunks uncompressed");
    cmd->add_option("--hwm", o->highWaterMark, "Receive queue, messages (0: unlimited)")
        ->capture_default_str();
    cmd->add_option("--split-mb", r.splitMb,
                    "Start a new file (OUT-000.mcap, OUT-001.mcap, ...) every M megabytes; each "
                    "part begins with the stream's StreamInfo");
    cmd->add_option("--client-key", o->clientKey,
                    "CURVE: this recorder's key file (keygen .key); its .pub must be allowed");
    cmd->add_option("--server-key", o->serverKey, "CURVE: the server's or relay's public key (.pub)");
    cmd->callback([o] { runRecord(*o); });
  }
  addPlayCommand(app);
  addTakeCommands(app);
}

}  // namespace ls::cli
