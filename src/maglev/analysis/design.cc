#include "maglev/analysis/design.h"

#include <algorithm>
#include <cmath>

#include "maglev/analysis/export.h"

namespace maglev::analysis {

DesignSummary summarize(const LinearSystem& ls, const DesignOptions& opt) {
  DesignSummary d;
  d.modes_discrete = modes(ls.closed_discrete);
  d.modes_continuous = modes(ls.closed_continuous);
  d.stable = d.modes_discrete.stable;
  d.levitation_damping = levitationDamping(d.modes_discrete);
  std::vector<int> units = opt.units;
  if (units.empty())
    for (int u = 0; u < static_cast<int>(ls.units.size()); ++u) units.push_back(u);
  for (int u : units) {
    UnitMargins um;
    um.unit = ls.units[u];
    um.discrete = margins(loopAtUnit(ls, u, true));
    if (opt.margins_continuous) um.continuous = margins(loopAtUnit(ls, u, false));
    d.gain_margin = std::min(d.gain_margin, um.discrete.gain_up);
    d.gain_reduction = std::max(d.gain_reduction, um.discrete.gain_down);
    d.phase_margin_deg = std::min(d.phase_margin_deg, um.discrete.phase_deg);
    d.delay_margin_s = std::min(d.delay_margin_s, um.discrete.delay_s);
    d.peak_sensitivity = std::max(d.peak_sensitivity, um.discrete.ms);
    for (double f : um.discrete.gain_crossovers_hz) d.max_crossover_hz = std::max(d.max_crossover_hz, f);
    d.margins.push_back(um);
  }
  if (opt.wave) d.wave = trackWaveResponse(ls, logFrequencies(opt.wave_f0, opt.wave_f1, opt.wave_points), true);
  return d;
}

nlohmann::json designJson(const LinearSystem& ls, const DesignSummary& d) {
  using nlohmann::json;
  json margins = json::array();
  for (const UnitMargins& m : d.margins)
    margins.push_back({{"unit", m.unit}, {"discrete", marginsJson(m.discrete)}, {"continuous", marginsJson(m.continuous)}});
  auto fin = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  json wave = json::object();
  if (d.wave.h.rows() > 0) {
    wave["freq_hz"] = d.wave.freq_hz;
    json outs = json::object();
    for (int k = 0; k < d.wave.h.cols(); ++k) {
      json mag = json::array(), ph = json::array();
      for (int i = 0; i < d.wave.h.rows(); ++i) {
        mag.push_back(std::abs(d.wave.h(i, k)));
        ph.push_back(std::arg(d.wave.h(i, k)) * 180.0 / 3.14159265358979323846);
      }
      outs[d.wave.outputs[k]] = {{"magnitude", mag}, {"phase_deg", ph}};
    }
    wave["outputs"] = outs;
    wave["input"] = "a unit sine wave of the track irregularity travelling past every coil, per metre";
  }
  return {{"scenario", ls.scenario.name},
          {"plant", ls.scenario.sim.plant},
          {"controller", ls.scenario.controller.type},
          {"control_period", ls.ts},
          {"operating_point", operatingPointJson(ls)},
          {"jacobian", {{"method", ls.jacobian}, {"max_relative_difference", fin(ls.jacobian_check)}}},
          {"stable", d.stable},
          {"levitation_damping", d.levitation_damping},
          {"worst",
           {{"gain_margin", fin(d.gain_margin)},
            {"gain_margin_db", fin(decibels(d.gain_margin))},
            {"gain_reduction_margin", d.gain_reduction},
            {"gain_reduction_margin_db", fin(decibels(d.gain_reduction))},
            {"phase_margin_deg", fin(d.phase_margin_deg)},
            {"delay_margin_s", fin(d.delay_margin_s)},
            {"peak_sensitivity", fin(d.peak_sensitivity)},
            {"max_crossover_hz", d.max_crossover_hz},
            {"peak_sensitivity_db", fin(decibels(d.peak_sensitivity))}}},
          {"modes_discrete", modesJson(d.modes_discrete)},
          {"modes_continuous", modesJson(d.modes_continuous)},
          {"margins", margins},
          {"track_wave", wave}};
}

}  // namespace maglev::analysis
