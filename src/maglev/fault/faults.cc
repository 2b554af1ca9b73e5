#include "maglev/fault/faults.h"

#include <algorithm>
#include <stdexcept>

namespace maglev::fault {

const std::vector<std::string>& kindNames() {
  static const std::vector<std::string> names = {"amplifier_off",  "current_stuck",
                                                 "sensor_stuck",   "sensor_bias",
                                                 "sensor_dropout", "sensor_noise",
                                                 "accelerometer_off"};
  return names;
}

const char* kindName(Kind k) { return kindNames()[static_cast<std::size_t>(k)].c_str(); }

FaultSchedule::FaultSchedule(const std::vector<FaultParams>& list,
                             const std::vector<std::string>& units) {
  const auto& names = kindNames();
  for (std::size_t i = 0; i < list.size(); ++i) {
    const FaultParams& p = list[i];
    const std::string key = "fault[" + std::to_string(i + 1) + "]";
    const auto k = std::find(names.begin(), names.end(), p.kind);
    if (k == names.end()) throw std::invalid_argument("key '" + key + ".kind': unknown kind '" + p.kind + "'");
    const auto u = std::find(units.begin(), units.end(), p.unit);
    if (u == units.end())
      throw std::invalid_argument("key '" + key + ".unit': this plant has no unit '" + p.unit + "'");
    Fault f;
    f.kind = static_cast<Kind>(k - names.begin());
    f.unit = static_cast<int>(u - units.begin());
    f.start = p.time;
    if (p.duration > 0.0) f.end = p.time + p.duration;
    f.value = p.value;
    faults_.push_back(f);
  }
  applied_.assign(faults_.size(), -1.0);
  last_.assign(faults_.size(), -1.0);
}

nlohmann::json FaultSchedule::toJson(const std::vector<std::string>& units, double period) const {
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const Fault& f = faults_[i];
    nlohmann::json e = {{"kind", kindName(f.kind)}, {"place", units[f.unit]}, {"value", f.value}};
    if (applied_[i] >= 0.0) {
      e["time"] = applied_[i];
      e["duration"] = last_[i] - applied_[i] + period;
    } else {
      e["time"] = nullptr;
      e["duration"] = 0.0;
    }
    out.push_back(e);
  }
  return out;
}

}  // namespace maglev::fault
