#include "maglev/metrics/table4.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "maglev/metrics/run_metrics.h"

namespace maglev::metrics {

using nlohmann::json;

const std::vector<PaperCase>& paperCases() {
  static const std::vector<PaperCase> cases = {
      {"straight_sine_pidsat", "straight_sine", "PIDSAT", {2.01, 0.5824, 2.5337, 1.1704, 1.1215, 0.4811}},
      {"straight_sine_robustpi", "straight_sine", "RobustPI", {1.80, 0.4288, 0.5272, 0.2956, 0.1906, 0.1071}},
      {"straight_random_pidsat", "straight_random", "PIDSAT", {2.23, 1.0925, 2.4255, 1.2355, 0.8993, 0.3657}},
      {"straight_random_robustpi", "straight_random", "RobustPI", {2.38, 2.2065, 0.6971, 0.3312, 0.2083, 0.1038}},
      {"vcurve_sine_pidsat", "vcurve_sine", "PIDSAT", {1.78, 0.2491, 2.5653, 0.9935, 0.6815, 0.2262}},
      {"vcurve_sine_robustpi", "vcurve_sine", "RobustPI", {1.52, 0.2330, 0.4627, 0.2675, 0.1373, 0.0726}},
      {"vcurve_random_pidsat", "vcurve_random", "PIDSAT", {2.11, 0.8065, 2.2024, 0.9746, 0.8114, 0.3691}},
      {"vcurve_random_robustpi", "vcurve_random", "RobustPI", {2.19, 0.9482, 0.7215, 0.3253, 0.2171, 0.0972}},
  };
  return cases;
}

namespace {

constexpr const char* kErrorKeys[] = {"max_e_front_mm", "max_e_rear_mm", "e_rms_front_mm",
                                      "e_rms_rear_mm"};

json paperJson(const PaperRow& p) {
  return {{"W", p.W}, {"a_m_rms", p.a_m_rms}, {"max_e_front_mm", p.max_e_front_mm},
          {"max_e_rear_mm", p.max_e_rear_mm}, {"e_rms_front_mm", p.e_rms_front_mm},
          {"e_rms_rear_mm", p.e_rms_rear_mm}};
}

std::string num(double v, int prec = 4) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

double reduction(double pid, double robust) { return pid > 0.0 ? 1.0 - robust / pid : 0.0; }

}  // namespace

json buildTable4(const std::vector<json>& reports) {
  const auto& cases = paperCases();
  if (reports.size() != cases.size()) throw std::invalid_argument("buildTable4: need eight reports");
  json out = {{"cases", json::array()}, {"claims", json::array()}};
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto& m = reports[i].at("metrics");
    json row = {{"case", cases[i].case_name},
                {"controller", cases[i].controller},
                {"scenario", cases[i].file + ".toml"},
                {"run_dir", cases[i].file},
                {"W", m.at("W").is_null() ? json(nullptr) : m.at("W")},
                {"W_rating", m.at("W_rating")},
                {"W_front_end", m.value("W_front_end", json(nullptr))},
                {"W_rear_end", m.value("W_rear_end", json(nullptr))},
                {"W_raw", m.value("W_raw", json(nullptr))},
                {"a_m_rms", m.at("a_m_rms")},
                {"a_m_rms_raw", m.at("a_m_rms_raw")},
                {"contacts", m.at("contacts")},
                {"status", reports[i].at("status")},
                {"comfort", m.value("comfort", json(nullptr))},
                {"paper", paperJson(cases[i].paper)}};
    for (const char* k : kErrorKeys) row[k] = m.at(k);
    out["cases"].push_back(row);
  }
  auto& claims = out["claims"];
  const auto& rows = out["cases"];
  // (1) RobustPI cuts gap error by over 70 % (front and rear, max and RMS) in each case.
  for (std::size_t c = 0; c < cases.size(); c += 2) {
    const auto& pid = rows[c];
    const auto& rob = rows[c + 1];
    bool holds = true;
    std::ostringstream d;
    d << "reductions (ours / paper's table):";
    for (const char* k : kErrorKeys) {
      const double r = reduction(pid[k].get<double>(), rob[k].get<double>());
      const double rp = reduction(pid["paper"][k].get<double>(), rob["paper"][k].get<double>());
      holds = holds && r > 0.70;
      d << " " << k << " " << num(100.0 * r, 1) << " % / " << num(100.0 * rp, 1) << " %;";
    }
    claims.push_back({{"name", "RobustPI cuts every gap-error figure by over 70 %, " +
                                   cases[c].case_name},
                      {"holds", holds},
                      {"detail", d.str()}});
  }
  // (2) Vertical curve: the front-rear difference of max|e| falls (paper: 1.5718 -> 0.1952 mm
  // sine, 1.2278 -> 0.3962 mm random).
  for (std::size_t c = 4; c < cases.size(); c += 2) {
    const double dp = rows[c]["max_e_front_mm"].get<double>() - rows[c]["max_e_rear_mm"].get<double>();
    const double dr =
        rows[c + 1]["max_e_front_mm"].get<double>() - rows[c + 1]["max_e_rear_mm"].get<double>();
    const auto& pp = cases[c].paper;
    const auto& pr = cases[c + 1].paper;
    std::ostringstream d;
    d << "front-rear difference of max|e|: PIDSAT " << num(dp) << " mm -> RobustPI " << num(dr)
      << " mm (paper: " << num(pp.max_e_front_mm - pp.max_e_rear_mm) << " -> "
      << num(pr.max_e_front_mm - pr.max_e_rear_mm) << " mm)";
    claims.push_back({{"name", "RobustPI reduces the front-rear difference of max|e| in one module, " +
                                   cases[c].case_name},
                      {"holds", std::abs(dr) < std::abs(dp)},
                      {"detail", d.str()}});
  }
  // (3) Ride comfort: W below 3.0 ("pass") for both controllers in every case.
  {
    bool holds = true;
    std::ostringstream d;
    d << "W:";
    for (std::size_t i = 0; i < cases.size(); ++i) {
      const bool has = !rows[i]["W"].is_null();
      const double w = has ? rows[i]["W"].get<double>() : 99.0;
      holds = holds && has && w < 3.0;
      d << " " << cases[i].file << " " << (has ? num(w, 2) : "n/a") << " ("
        << (has ? sperlingRating(w) : "n/a") << ");";
    }
    claims.push_back({{"name", "Ride comfort: W < 3.0 (pass) for both controllers in every case"},
                      {"holds", holds},
                      {"detail", d.str()}});
  }
  // (4) The front suspension point (leading coil, eddy loss) has the larger max|e|, more so
  // under PIDSAT (paper 3.2.1, straight cases).
  for (std::size_t c = 0; c < 4; c += 2) {
    const double pf = rows[c]["max_e_front_mm"].get<double>(), pr = rows[c]["max_e_rear_mm"].get<double>();
    const double rf = rows[c + 1]["max_e_front_mm"].get<double>(),
                 rr = rows[c + 1]["max_e_rear_mm"].get<double>();
    std::ostringstream d;
    d << "max|e| front/rear: PIDSAT " << num(pf) << " / " << num(pr) << " mm, RobustPI " << num(rf)
      << " / " << num(rr) << " mm";
    claims.push_back({{"name", "Front point worse than rear, more so under PIDSAT, " + cases[c].case_name},
                      {"holds", pf > pr && rf > rr && (pf - pr) > (rf - rr)},
                      {"detail", d.str()}});
  }
  // (5) Our own acceptance: no skid or rail contact inside any metrics window.
  {
    long long total = 0;
    for (const auto& r : rows) total += r["contacts"].get<long long>();
    claims.push_back({{"name", "No contact inside any case's metrics window"},
                      {"holds", total == 0},
                      {"detail", "contact episodes in the windows: " + std::to_string(total)}});
  }
  return out;
}

std::string table4Markdown(const json& table, double wall_seconds, unsigned jobs) {
  std::ostringstream o;
  o << "# Table 4: ours beside the paper's\n\n"
    << "Each cell: ours / paper. Errors in mm at the front and rear control units of the front "
       "module (bogie 1, left); a_m,RMS in m/s^2 at the front unit; W = Sperling index of the car "
       "body's vertical acceleration at its centre (curve acceleration subtracted, SPEC 7).\n\n"
    << "| case | controller | W | a_m,RMS | max\\|e\\| front | max\\|e\\| rear | e_RMS front | "
       "e_RMS rear | contacts |\n"
    << "|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : table["cases"]) {
    const auto& p = r["paper"];
    auto cell = [&](const char* k, int prec) {
      const std::string ours = r[k].is_null() ? "n/a" : num(r[k].get<double>(), prec);
      return ours + " / " + num(p[k].get<double>(), prec);
    };
    o << "| " << r["case"].get<std::string>() << " | " << r["controller"].get<std::string>()
      << " | " << cell("W", 2) << " | " << cell("a_m_rms", 4) << " | " << cell("max_e_front_mm", 4)
      << " | " << cell("max_e_rear_mm", 4) << " | " << cell("e_rms_front_mm", 4) << " | "
      << cell("e_rms_rear_mm", 4) << " | " << r["contacts"].get<long long>() << " |\n";
  }
  // Ride comfort (SPEC 13): ours only, the paper reports Sperling's W alone.
  bool any_comfort = false;
  for (const auto& r : table["cases"]) any_comfort = any_comfort || r.value("comfort", json()).is_object();
  if (any_comfort) {
    o << "\n## Ride comfort, ISO 2631 / EN 12299 (ours)\n\n"
      << "Car body at its centre (ends for N_z), curve acceleration subtracted as for W. a_w: "
         "weighted RMS [m/s^2]; MTVV: largest 1-s running RMS [m/s^2]; VDV [m/s^1.75]; N_z = 6 "
         "a_Wb,95 over 5-s blocks, the vertical part of EN 12299's N_MV only.\n\n"
      << "| case | controller | a_w Wk | a_w Wb | MTVV Wk | VDV Wk | crest Wk | N_z centre | N_z front end | "
         "N_z rear end |\n|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& r : table["cases"]) {
      const json c = r.value("comfort", json());
      auto val = [&](const char* point, const char* k, int prec) {
        if (!c.is_object() || !c.contains(point) || !(*c.find(point)).value(k, json()).is_number())
          return std::string("n/a");
        return num((*c.find(point))[k].get<double>(), prec);
      };
      o << "| " << r["case"].get<std::string>() << " | " << r["controller"].get<std::string>() << " | "
        << val("center", "a_wk", 4) << " | " << val("center", "a_wb", 4) << " | " << val("center", "mtvv_wk", 4)
        << " | " << val("center", "vdv_wk", 4) << " | " << val("center", "crest_wk", 2) << " | "
        << val("center", "n_z", 3) << " | " << val("front_end", "n_z", 3) << " | " << val("rear_end", "n_z", 3)
        << " |\n";
    }
  }
  o << "\n## The paper's claims, checked on our numbers\n\n";
  for (const auto& c : table["claims"])
    o << "- **" << (c["holds"].get<bool>() ? "holds" : "does not hold") << "**: "
      << c["name"].get<std::string>() << ". " << c["detail"].get<std::string>() << "\n";
  o << "\n(" << num(wall_seconds, 2) << " s wall for the eight runs, " << jobs << " jobs.)\n";
  return o.str();
}

}  // namespace maglev::metrics
