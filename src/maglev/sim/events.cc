#include "maglev/sim/events.h"

namespace maglev::sim {

const char* eventName(EventKind k) {
  switch (k) {
    case EventKind::skid_contact: return "skid_contact";
    case EventKind::rail_contact: return "rail_contact";
    case EventKind::deep_saturation: return "deep_saturation";
    case EventKind::out_of_fit: return "out_of_fit";
    case EventKind::current_upper_limit: return "current_upper_limit";
    case EventKind::current_lower_limit: return "current_lower_limit";
    case EventKind::non_finite: return "non_finite";
    default: return "unknown";
  }
}

PlaceKind placeKind(EventKind k) {
  if (k == EventKind::current_upper_limit || k == EventKind::current_lower_limit) {
    return PlaceKind::unit;
  }
  return k == EventKind::non_finite ? PlaceKind::plant : PlaceKind::coil;
}

EventLog::EventLog(int places, double dt, double window_start)
    : places_(places), dt_(dt), window_start_(window_start) {
  for (int k = 0; k < kKinds; ++k) longest_[k] = {static_cast<EventKind>(k), 0, 0.0, 0.0};
  for (auto& a : active_) a.assign(places, -1.0);
  for (auto& a : total_) a.assign(places, 0.0);
  stored_.reserve(256);
}

void EventLog::close(EventKind kind, int place, double start, double t_stop) {
  // The condition held at the steps start .. t_stop - dt: duration counts whole steps.
  const double duration = t_stop - start;
  const int k = static_cast<int>(kind);
  ++counts_[k];
  if (t_stop - dt_ >= window_start_ - 0.5 * dt_) ++in_window_[k];
  total_[k][place] += duration;
  if (duration > longest_[k].duration) longest_[k] = {kind, place, start, duration};
  if (stored_.size() < kMaxStored) {
    stored_.push_back({kind, place, start, duration});
  } else {
    truncated_ = true;
  }
}

void EventLog::finish(double t_end) {
  for (int k = 0; k < kKinds; ++k)
    for (int p = 0; p < places_; ++p)
      if (active_[k][p] >= 0.0) {
        close(static_cast<EventKind>(k), p, active_[k][p], t_end + dt_);
        active_[k][p] = -1.0;
        --open_;
      }
}

double EventLog::totalTime(EventKind k, int place) const {
  return total_[static_cast<int>(k)][place];
}

nlohmann::json EventLog::toJson(const std::vector<std::string>& coil_names,
                                const std::vector<std::string>& unit_names) const {
  nlohmann::json counts = nlohmann::json::object(), window = nlohmann::json::object();
  for (int k = 0; k < kKinds; ++k) {
    counts[eventName(static_cast<EventKind>(k))] = counts_[k];
    window[eventName(static_cast<EventKind>(k))] = in_window_[k];
  }
  auto placeName = [&](const Episode& e) -> std::string {
    const PlaceKind kind = placeKind(e.kind);
    if (kind == PlaceKind::plant) return "plant";
    const auto& names = kind == PlaceKind::unit ? unit_names : coil_names;
    return e.place < static_cast<int>(names.size()) ? names[e.place] : std::to_string(e.place);
  };
  nlohmann::json eps = nlohmann::json::array();
  for (const auto& e : stored_) {
    eps.push_back({{"kind", eventName(e.kind)}, {"place", placeName(e)}, {"start", e.start},
                   {"duration", e.duration}});
  }
  // Per kind with at least one episode: the longest one, where and when (the summary to read
  // first; it covers the episodes past the stored 2000 too).
  nlohmann::json longest = nlohmann::json::object();
  for (int k = 0; k < kKinds; ++k) {
    if (counts_[k] == 0) continue;
    const Episode& e = longest_[k];
    longest[eventName(e.kind)] = {{"place", placeName(e)}, {"start", e.start},
                                  {"duration", e.duration}};
  }
  return {{"counts", counts}, {"counts_in_window", window}, {"longest", longest},
          {"episodes", eps}, {"episodes_truncated", truncated_}};
}

}  // namespace maglev::sim
