#pragma once
// FrameReceiver: the receiving end of a stream, free of any transport. It is fed messages
// (topic, payload) as they arrive — from a ZeroMQ Subscriber (net::StreamClient), a recording,
// or a test — and
// - follows StreamInfo at any time: the first one chooses the layers the budget allows; a later
//   one that differs (light count, layers, method, filter, fps, a restarted server's clock
//   offset) starts a new *segment*, chooses again and drops what was assembled for the old one;
// - assembles each frame from its layers and keeps only the newest complete frame (a mailbox:
//   a slow consumer never works through a backlog; frames replaced unseen are counted);
// - takes the budget: exactly the first `lights` lights, `layers` layers, or the most layers
//   whose byte rate fits (estimated from StreamInfo, then adapted to the measured rate);
// - detects a restarted stream whose sequence goes back (a new segment) and sequence gaps;
// - checks what it is sent: the payload's stream id and layer against its topic, a sequence
//   number against the stream's recent ones (a number far ahead of what the elapsed time allows
//   is refused, and an incomplete frame held under an absurd number gives way to the valid
//   stream behind it), the decoded lights' luminance against the frame's total_rgb (within the
//   wire's quantisation), and lights that rescaling would make non-finite;
// - counts every rejected message by reason.
// - takes one light level instead (schema 1.2 streams with levels, budget.weights = Cells): the
//   level is one complete message on its own topic, chosen by the same budgets (the largest
//   level within `lights`, level `layers - 1`, the largest whose byte rate fits, or the
//   smallest whose estimated error reaches targetError); layers and levels are never mixed.
// - hands a level's per-light extents (schema 1.5, ReceivedFrame::extents) to the consumer with
//   its lights; a level whose light_extent is neither absent nor one byte per light is refused
//   (RejectReason::kExtentSize).
// - with options.backdrop, takes the environment image too (schema 1.5, its own sticky topic,
//   environment.h): each one decoded and checked (sizes bounded before decompression, values
//   finite; refusals counted with the backdrop's own reasons) and the newest kept apart from
//   the frames (backdrop(), takeBackdrop()); its bytes never count against a byte-rate budget.
// topics() is what the transport must subscribe to; it changes with the choice of layers.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ls/core/light_set.h"
#include "ls/wire/assembler.h"
#include "ls/wire/environment.h"
#include "ls/wire/frame.h"

namespace ls::wire {

/// Which lists of a stream to take: the equal-power progressive layers, or one complete light
/// level (cell-weighted on a `serve --weights cells` or `both` stream). Cells is the default of
/// every reader: a level carries the map's power over each light's own cell (several times less
/// error per light than the layers). A stream that has only one kind is taken as it is, and
/// choiceReason() says so.
enum class StreamWeights { Equal, Cells };
const char* streamWeightsName(StreamWeights w);

/// How much of a stream to take. The first that is set wins: lights, level, layers, bytes/s,
/// target error; none set takes every layer (the largest level). Built from what a user asked
/// for by wire::budgetFromRequest (budget_request.h), the one mapping of listen, record and
/// lightstream-client.
struct ReceiverBudget {
  /// Layers: exactly the first `lights` lights (rescaled). Levels: the largest level of at most
  /// `lights` lights (level 0 when even that has more).
  std::size_t lights = 0;
  /// Exactly light level `level` (-1: not set), whatever `weights` says. A stream without that
  /// level (fewer levels, or none) is refused: no frame is taken and refusal() says why.
  int level = -1;
  /// Layers 0 .. layers-1 (0: not set); the equal-power layers only (a level is `level`).
  int layers = 0;
  /// The most layers (the largest level) whose estimated rate fits; then adapted to the
  /// measured rate (a layer / level dropped when more arrives than the budget, added back when
  /// there is room).
  double bytesPerSecond = 0.0;
  /// The fewest layers (the smallest level) whose estimated diffuse error is at most this:
  /// layers from layer 0's layer_error of the frames (re-chosen as they change, at most once
  /// per two rate windows), levels from StreamInfo's level_error.
  double targetError = 0.0;
  StreamWeights weights = StreamWeights::Cells;
  /// Levels: re-choose the level at run time (the byte rate measured, newer error estimates).
  /// false: the level stays as first chosen until requestLevel() changes it (a client whose own
  /// controller moves it, net::StreamClient under lightstream-client --frame-ms / --rate).
  bool adaptLevel = true;
};

/// A target-error client re-chooses its level as the server's estimates change: up at once when
/// its level's error exceeds the target, down only to a level whose error is at most this
/// fraction of the target (hysteresis against estimates that hover at the target).
inline constexpr double kTargetDownMargin = 0.8;

struct FrameReceiverOptions {
  std::string stream = "default";
  ReceiverBudget budget;
  double rateWindowSeconds = 1.0;  ///< window of the measured byte rate
  /// Take the environment image (topicForBackdrop) too; without, its topic is not in topics()
  /// and a message on it is ignored.
  bool backdrop = false;
};

/// One frame as a consumer uses it.
struct ReceivedFrame {
  FrameMeta meta;                ///< sequence, capture / publish times, filter, fps
  std::size_t lightCount = 0;    ///< N of the whole frame
  int layers = 0;                ///< layers used (0 for a level)
  int level = -1;                ///< the level taken (-1: layers); then lightCount = n_k
  float estimatedError = 0.0f;   ///< the server's estimate for this prefix / level (diffuse)
  std::uint64_t segment = 0;     ///< which segment of the stream (0 = the first StreamInfo)
  LightSet lights;               ///< the first n lights, rescaled by N / n; or the level's list
  /// 1.5, a level: each light's angular extent, radians (the radius of the disc its cell's
  /// power is spread over: the size of its shadow's penumbra), one per light; empty when not
  /// known (layers, equal levels, a 1.4 server).
  std::vector<float> extents;
  /// meta.sh: the frame's SH L2 ambient (from layer 0 or the level; nullopt from a 1.1 stream).
  const std::optional<ShCoefficients>& sh() const { return meta.sh; }
};

/// Why a message was not used.
enum class RejectReason : int {
  kMalformed = 0,     ///< not a valid message of its kind (decoder error)
  kOtherMajor,        ///< another major schema version
  kWrongStream,       ///< payload stream id differs from the receiver's / the topic's
  kWrongLayer,        ///< payload layer differs from its topic's
  kUnknownTopic,      ///< not a topic of this stream
  kNoInfo,            ///< a layer before any StreamInfo
  kStale,             ///< an older frame than the one held (or a re-send of a returned one)
  kDuplicate,         ///< a layer already held
  kInconsistent,      ///< a layer that does not fit the other layers of its frame
  kSequenceJump,      ///< a sequence number far ahead of the stream's (more than the elapsed
                      ///< time at the stream's rate allows): a lone absurd number is ignored
  kPowerMismatch,     ///< decoded lights whose luminance exceeds the frame's total_rgb
  kNotFinite,         ///< rescaling (N / n) would overflow: the frame is refused
  kExtentSize,        ///< a light_extent that is neither empty nor one byte per level light (1.5)
  // The environment image's own (1.5; EnvironmentRefusal):
  kBackdropMalformed,  ///< not an EnvironmentImage (protobuf, stream id, encoding)
  kBackdropOversize,   ///< above 16 KB, or width x height out of range
  kBackdropCorrupt,    ///< data that does not decompress to exactly its size
  kBackdropNotFinite,  ///< a scale or value that is not finite
  kBackdropStale,      ///< older than the image held
  kCount
};
const char* rejectReasonName(RejectReason r);

struct ReceiverStats {
  std::uint64_t messages = 0;      ///< messages fed
  std::uint64_t bytes = 0;         ///< their topic + payload bytes
  std::uint64_t frames = 0;        ///< frames handed out by take()
  /// Sequence gaps between frames handed out, same segment: replaced + lost (a consumer slower
  /// than the stream misses the frames replaced in its mailbox, by design).
  std::uint64_t missedFrames = 0;
  std::uint64_t replaced = 0;      ///< complete frames replaced in the mailbox before take()
  /// Frames that never arrived whole: gaps in the sequence numbers of the complete frames, same
  /// segment (the link, the publisher's queue, a layer / level refused, a subscription change).
  std::uint64_t lostFrames = 0;
  std::uint64_t segments = 0;      ///< segments seen (the first StreamInfo starts segment 0)
  std::uint64_t heartbeats = 0;
  std::uint64_t stats = 0;         ///< Stats messages decoded
  std::uint64_t backdrops = 0;     ///< environment images accepted
  std::uint64_t backdropBytes = 0; ///< topic + payload bytes of the backdrop topic
  std::array<std::uint64_t, static_cast<std::size_t>(RejectReason::kCount)> rejected{};
  std::uint64_t rejectedTotal() const;
  /// "212 rejected: 200 malformed, 12 schema major" ("" when none).
  std::string describeRejections() const;
};

class FrameReceiver {
 public:
  explicit FrameReceiver(FrameReceiverOptions options);

  /// Feeds one message. `receiveNs`: local monotonic time of its arrival (byte-rate budget).
  void feed(std::string_view topic, std::span<const std::uint8_t> payload,
            std::uint64_t receiveNs);
  /// The newest complete frame not handed out before, or nullopt.
  std::optional<ReceivedFrame> take();
  /// Re-evaluates a byte-rate budget at local time `nowNs` (call after feeding a batch).
  void tick(std::uint64_t nowNs);

  /// The topics to subscribe to now: info, heartbeat, stats, and the chosen layers.
  const std::vector<std::string>& topics() const { return topics_; }
  const std::optional<StreamInfoData>& info() const { return info_; }
  /// Layers taken (0 before StreamInfo and while taking a level).
  int layers() const { return layers_; }
  /// The level taken (-1: layers, or before StreamInfo).
  int level() const { return level_; }
  /// Moves to another level at run time without a dark frame: the new level's topic is added
  /// to topics() next to the current one, frames of the current level are still handed out,
  /// and the first complete frame of the new level newer than those switches over (the old
  /// topic leaves topics(), choiceReason() becomes "level k (n lights): <why>"). Asking for the
  /// current level cancels a pending switch. False (nothing changes) on a stream without
  /// levels, while taking layers, or for a level the stream does not have.
  bool requestLevel(int level, std::string why);
  /// The level being switched to (-1: none).
  int pendingLevel() const { return nextLevel_; }
  /// What was chosen and why, one line ("level 2 (72 lights): estimated error 0.0031 <= target
  /// 0.005"); empty before StreamInfo.
  const std::string& choiceReason() const { return reason_; }
  /// Why the stream cannot give what the budget asks for, one line ("level 9 asked for, but the
  /// stream has levels 0..4"); empty when it can (and before StreamInfo). While set, nothing
  /// but info, heartbeat and stats is subscribed and no frame is handed out; a later StreamInfo
  /// (a new segment) chooses again.
  const std::string& refusal() const { return refusal_; }
  /// Lights per frame handed out (0 before StreamInfo).
  std::size_t lightsPerFrame() const { return keep_; }
  /// The current segment (0 before and after the first StreamInfo).
  std::uint64_t segment() const { return segment_; }
  /// One line for every new segment, in order, each handed out once ("segment 1: ...").
  std::optional<std::string> takeEvent();
  const std::optional<HeartbeatData>& lastHeartbeat() const { return heartbeat_; }
  /// The newest Stats message of the stream (decoded and checked: bounded sizes, finite
  /// times; a refused one is counted in stats().rejected and leaves this unchanged).
  const std::optional<StatsData>& lastStats() const { return stats_; }
  /// The newest Stats message not handed out before, or nullopt (a client that prints the
  /// server's statistics polls this once per frame).
  std::optional<StatsData> takeStats();
  const ReceiverStats& stats() const { return counters_; }
  /// The newest accepted environment image (nullopt before one; kept across segments until the
/// next arrives).
  const std::optional<EnvironmentImageData>& backdrop() const { return backdrop_; }
  /// The newest environment image not handed out before, or nullopt.
  std::optional<EnvironmentImageData> takeBackdrop();
  /// Layer bytes per second measured over the last full rate window.
  double bytesPerSecond() const { return rate_; }

  /// Estimated bytes per second of layers 0..k-1 of a stream (payload + topics).
  static double estimateBytesPerSecond(const StreamInfoData& info, int layers);
  /// Estimated bytes per second of level k of a stream (payload + topic).
  static double estimateLevelBytesPerSecond(const StreamInfoData& info, int level);

 private:
  void reject(RejectReason r) { ++counters_.rejected[static_cast<std::size_t>(r)]; }
  void onInfo(std::span<const std::uint8_t> payload);
  void onLayer(int topicLayer, std::span<const std::uint8_t> payload, std::uint64_t receiveNs);
  void onLevel(int topicLevel, std::span<const std::uint8_t> payload, std::uint64_t receiveNs);
  void onBackdrop(std::span<const std::uint8_t> payload);
  // info, heartbeat, stats (and the backdrop when taken): the topics of every choice
  void baseTopics();
  // The checks of a frame's sequence number shared by layers and levels: false when refused.
  bool admitSequence(std::uint64_t seq, std::uint64_t receiveNs);
  void newSegment(std::string why);
  // A frame `seq` arrived whole and goes into the mailbox: counts the frames lost before it.
  void complete(std::uint64_t seq);
  void choose();
  // lights, level or layers set: the choice is fixed (no byte-rate or target-error moves)
  bool fixedBudget() const;
  // rechoose: on a StreamInfo repeat's newer error estimates (a margin before going down)
  void chooseLevel(bool rechoose = false);
  void setLayers(int layers);
  void setLevel(int level);
  void retargetLayers(const std::vector<float>& layerError, std::uint64_t receiveNs);

  FrameReceiverOptions options_;
  std::string infoTopic_, heartbeatTopic_, statsTopic_;
  std::optional<StreamInfoData> info_;
  FrameAssembler assembler_;
  int layers_ = 0;
  int level_ = -1;
  int nextLevel_ = -1;       // requestLevel(): subscribed too, taken on its first newer frame
  std::string nextWhy_;
  std::size_t keep_ = 0;
  std::string reason_;
  std::string refusal_;
  bool retargeted_ = false;  // layers by target error: chosen on a frame's errors yet
  std::optional<ReceivedFrame> pending_;
  std::optional<std::uint64_t> lastTaken_;
  std::optional<std::uint64_t> lastComplete_;  // newest frame that arrived whole (lostFrames)
  std::optional<std::uint64_t> lastSequence_;  // newest sequence accepted into the assembler
  std::uint64_t lastSequenceNs_ = 0;           // and when
  std::uint64_t segment_ = 0;
  std::vector<std::string> events_;
  std::vector<std::string> topics_;
  std::optional<HeartbeatData> heartbeat_;
  std::optional<StatsData> stats_;
  bool statsFresh_ = false;  // stats_ not yet handed out by takeStats()
  std::optional<EnvironmentImageData> backdrop_;
  bool backdropFresh_ = false;  // backdrop_ not yet handed out by takeBackdrop()
  std::optional<std::uint64_t> backdropSeq_;  // its sequence, this segment (reset by a new one)
  ReceiverStats counters_;
  // Measured layer bytes: the current window and the rate of the last full one.
  std::uint64_t windowStartNs_ = 0;
  std::uint64_t windowBytes_ = 0;
  double rate_ = 0.0;
  std::uint64_t lastChangeNs_ = 0;
  bool windowStarted_ = false;
};

}  // namespace ls::wire
