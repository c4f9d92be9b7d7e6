// Player: see player.h.
#include "ls/record/player.h"

#include <algorithm>
#include <vector>

#include <spdlog/spdlog.h>

#include "ls/wire/frame.h"
#include "ls/wire/stream_writer.h"
#include "ls/wire/topic.h"

namespace ls::record {

Result<double> parseSpeed(const std::string& text, const std::string& option) {
  if (text == "max") return 0.0;
  double speed = 0.0;
  try {
    std::size_t used = 0;
    speed = std::stod(text, &used);
    if (used != text.size()) throw std::invalid_argument(text);
  } catch (const std::exception&) {
    return makeError(ErrorCode::kInvalidArgument,
                     option + " '" + text + "': a speed factor (1, 2, 0.5) or max");
  }
  if (!(speed > 0.0 && speed <= 1000.0)) {
    return makeError(ErrorCode::kInvalidArgument, option + " must be in (0, 1000] or max");
  }
  return speed;
}

Result<std::unique_ptr<Player>> Player::open(const std::filesystem::path& path,
                                             PlayerOptions options) {
  if (options.startS < 0.0 || options.endS < 0.0 ||
      (options.endS > 0.0 && options.endS <= options.startS)) {
    return makeError(ErrorCode::kInvalidArgument,
                     "--start and --end: seconds from the take's start, start < end");
  }
  if (!(options.maxGapS >= 0.0)) return makeError(ErrorCode::kInvalidArgument, "--max-gap must be >= 0");
  Result<std::unique_ptr<McapReader>> opened = McapReader::open(path);
  if (!opened) return opened.status();
  std::unique_ptr<Player> p(new Player());
  p->path_ = path;
  p->options_ = options;
  p->reader_ = std::move(opened.value());
  // The take's stream id and first StreamInfo (published first, so clients start at once).
  bool any = false;
  const McapReadResult probe = p->reader_->read([&](const McapMessageView& m) {
    if (!any) p->firstLog_ = m.logTimeNs;
    any = true;
    p->firstLog_ = std::min(p->firstLog_, m.logTimeNs);
    const wire::TopicParts parts = wire::parseTopic(m.channel->topic);
    if (parts.kind == wire::TopicKind::kInfo) {
      p->stream_ = parts.stream;
      p->infoTopic_ = m.channel->topic;
      p->infoPayload_.assign(reinterpret_cast<const char*>(m.data.data()), m.data.size());
      return false;
    }
    return true;
  });
  for (const McapIssue& i : probe.issues) spdlog::warn("{}: {}", path.string(), i.message);
  if (!any) return makeError(ErrorCode::kEmpty, path.string() + ": no messages to play");
  if (p->infoTopic_.empty()) spdlog::warn("{}: no StreamInfo in the take", path.string());
  // The take's end: from the summary, else a scan.
  if (p->reader_->statistics()) {
    p->lastLog_ = p->reader_->statistics()->messageEndTime;
  } else {
    (void)p->reader_->read([&](const McapMessageView& m) {
      p->lastLog_ = std::max(p->lastLog_, m.logTimeNs);
      return true;
    });
  }
  p->lastLog_ = std::max(p->lastLog_, p->firstLog_);
  p->durationS_ = static_cast<double>(p->lastLog_ - p->firstLog_) * 1e-9;
  if (options.startS > p->durationS_) {
    return makeError(ErrorCode::kEmpty,
                     fmt::format("{}: --start {:g} s is past the end of the take ({:.3f} s): "
                                 "nothing to play",
                                 path.string(), options.startS, p->durationS_));
  }
  return p;
}

Result<PlayReport> Player::play(wire::MessageSink& out, const Pacer::Idle& idle,
                                const std::atomic<bool>& stop) {
  const PlayerOptions& o = options_;
  const std::uint64_t startNs = firstLog_ + static_cast<std::uint64_t>(o.startS * 1e9);
  const std::uint64_t endNs =
      o.endS > 0.0 ? firstLog_ + static_cast<std::uint64_t>(o.endS * 1e9) : ~0ull;
  PacerOptions po;
  po.speed = o.speed;
  po.maxStep = std::chrono::milliseconds(100);
  po.fineWait = std::chrono::milliseconds(2);
  Pacer pacer(po);
  PlayReport report;
  report.paced = pacer.paced();
  // Jitter: how late each message went out against its schedule.
  std::vector<double> lateUs;
  const std::string where = path_.string();
  const auto publish = [&](std::string_view topic, std::span<const std::uint8_t> data) {
    out.write(topic, data, wire::monotonicNowNs());
    ++report.published;
  };
  do {
    pacer.start();
    bool infoSent = false;
    // Pauses longer than maxGapS (or a damaged time far ahead) are cut short: skippedNs is
    // taken off the schedule, so play never waits on a time from the file for long.
    const auto maxGapNs = static_cast<std::uint64_t>(o.maxGapS * 1e9);
    std::uint64_t prevLog = startNs, skippedNs = 0;
    std::string pendingTopic = infoTopic_, pendingInfo = infoPayload_;
    const McapReadResult res = reader_->read([&](const McapMessageView& m) {
      if (stop.load()) return false;
      const wire::TopicParts parts = wire::parseTopic(m.channel->topic);
      if (m.logTimeNs < startNs) {
        if (parts.kind == wire::TopicKind::kInfo) {
          pendingTopic = m.channel->topic;
          pendingInfo.assign(reinterpret_cast<const char*>(m.data.data()), m.data.size());
        }
        return true;
      }
      if (m.logTimeNs > endNs) return false;
      if (m.logTimeNs > prevLog && m.logTimeNs - prevLog > maxGapNs) {
        skippedNs += m.logTimeNs - prevLog - maxGapNs;
        spdlog::warn("{}: a {:.1f} s pause in the take, played as {:g} s", where,
                     static_cast<double>(m.logTimeNs - prevLog) * 1e-9, o.maxGapS);
      }
      prevLog = std::max(prevLog, m.logTimeNs);
      if (pacer.paced()) {
        const std::uint64_t at =
            m.logTimeNs - startNs >= skippedNs ? m.logTimeNs - startNs - skippedNs : 0;
        if (!pacer.wait(std::chrono::nanoseconds(at), stop, idle)) return false;
        if (lateUs.size() < 10'000'000) {
          lateUs.push_back(std::chrono::duration<double, std::micro>(pacer.lateness()).count());
        }
      }
      if (!infoSent && parts.kind != wire::TopicKind::kInfo && !pendingTopic.empty()) {
        publish(pendingTopic, wire::bytesOf(pendingInfo));
      }
      infoSent = true;
      publish(m.channel->topic, m.data);
      return true;
    });
    for (const McapIssue& i : res.issues) spdlog::warn("{}: {}", where, i.message);
    ++report.passes;
    if (report.published == 0) break;  // a loop of nothing would spin
  } while (o.loop && !stop.load());
  if (!lateUs.empty()) {
    std::sort(lateUs.begin(), lateUs.end());
    report.latenessP50Us = lateUs[lateUs.size() / 2];
    report.latenessP99Us = lateUs[std::min(lateUs.size() - 1, lateUs.size() * 99 / 100)];
  } else {
    report.paced = false;
  }
  if (report.published == 0 && !stop.load()) {
    return makeError(ErrorCode::kEmpty,
                     fmt::format("{}: no message between --start {:g} s and --end {} of the take "
                                 "({:.3f} s): played 0 messages",
                                 where, o.startS, o.endS > 0.0 ? fmt::format("{:g} s", o.endS) : "(its end)",
                                 durationS_));
  }
  return report;
}

}  // namespace ls::record
