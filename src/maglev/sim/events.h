#pragma once
/// Events of a run (SPEC 4): contacts, deep saturation, out-of-fit evaluations, currents at a
/// limit, non-finite state. Checked at step boundaries and counted as episodes: a run of
/// consecutive steps with the condition, with its first time, duration and place.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace maglev::sim {

enum class EventKind : std::uint8_t {
  skid_contact,
  rail_contact,
  deep_saturation,
  out_of_fit,
  current_upper_limit,
  current_lower_limit,
  non_finite,
  kCount
};
/// Snake-case name of an event kind, as written in metrics.json.
const char* eventName(EventKind k);

/// One episode: the condition held from `start` for `duration` seconds at `place`.
struct Episode {
  EventKind kind;
  int place;
  double start;
  double duration;
};

/// Episode tracker over a fixed set of places (coils or units); allocation-free per step
/// except when an episode ends and is stored (at most `kMaxStored`, the rest only counted).
class EventLog {
 public:
  static constexpr std::size_t kMaxStored = 2000;
  /// `places`: number of places (the largest of coils and units).
  explicit EventLog(int places, double dt, double window_start);
  /// Reports the condition `on` of `kind` at `place` at step time t.
  void mark(EventKind kind, int place, bool on, double t) {
    auto& s = active_[static_cast<int>(kind)][place];
    if (on) {
      if (s < 0.0) s = t, ++open_;
    } else if (s >= 0.0) {
      close(kind, place, s, t);
      s = -1.0, --open_;
    }
  }
  /// Number of episodes open now (of every kind and place): when 0, marking a condition that
  /// is off everywhere changes nothing, and the caller may skip it.
  int openEpisodes() const { return open_; }
  /// Closes every open episode at the run's end time t_end (the last step counts).
  void finish(double t_end);
  /// Number of episodes of a kind (stored or not).
  std::int64_t count(EventKind k) const { return counts_[static_cast<int>(k)]; }
  /// Episodes of a kind that overlap the metrics window.
  std::int64_t countInWindow(EventKind k) const { return in_window_[static_cast<int>(k)]; }
  /// Total time spent in a kind at a place [s].
  double totalTime(EventKind k, int place) const;
  const std::vector<Episode>& episodes() const { return stored_; }
  /// The longest episode of a kind over the whole run (the earliest of equal ones; stored or
  /// not); duration 0 when the kind has none.
  const Episode& longest(EventKind k) const { return longest_[static_cast<int>(k)]; }
  /// JSON: counts, in-window counts, the longest episode per kind, episodes with place names.
  nlohmann::json toJson(const std::vector<std::string>& coil_names,
                        const std::vector<std::string>& unit_names) const;

 private:
  void close(EventKind kind, int place, double start, double t_stop);
  static constexpr int kKinds = static_cast<int>(EventKind::kCount);
  int places_;
  double dt_, window_start_;
  std::array<std::vector<double>, kKinds> active_;  // start time of the open episode, or -1
  std::array<std::vector<double>, kKinds> total_;
  std::array<std::int64_t, kKinds> counts_{};
  std::array<std::int64_t, kKinds> in_window_{};
  std::vector<Episode> stored_;
  std::array<Episode, kKinds> longest_{};
  bool truncated_ = false;
  int open_ = 0;
};

/// What an episode's place numbers: a coil, a control unit (current limits), or the whole
/// plant (non_finite, whose place number is 0 and means nothing).
enum class PlaceKind { coil, unit, plant };
PlaceKind placeKind(EventKind k);

}  // namespace maglev::sim
