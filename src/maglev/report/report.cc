#include "maglev/report/report.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>

#include "maglev/io/config.h"
#include "maglev/io/params.h"

namespace maglev::report {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// Unit and doc text of every scenario key, from the parameter registry (io/params.h).
struct KeyInfo {
  std::string key, unit, doc;
};
struct KeyCollector {
  std::vector<KeyInfo> keys;
  void real(std::string_view k, double&, std::string_view unit, double, double, std::string_view doc) {
    keys.push_back({std::string(k), std::string(unit), std::string(doc)});
  }
  void integer(std::string_view k, std::int64_t&, std::string_view unit, std::int64_t, std::int64_t,
               std::string_view doc) {
    keys.push_back({std::string(k), std::string(unit), std::string(doc)});
  }
  void boolean(std::string_view k, bool&, std::string_view doc) {
    keys.push_back({std::string(k), "", std::string(doc)});
  }
  void choice(std::string_view k, std::string&, std::initializer_list<std::string_view>, std::string_view doc) {
    keys.push_back({std::string(k), "", std::string(doc)});
  }
  void text(std::string_view k, std::string&, std::string_view doc) {
    keys.push_back({std::string(k), "", std::string(doc)});
  }
  void strings(std::string_view k, std::vector<std::string>&, std::string_view doc) {
    keys.push_back({std::string(k), "", std::string(doc)});
  }
};

const std::vector<KeyInfo>& keyInfo() {
  static const std::vector<KeyInfo> info = [] {
    Scenario s;
    KeyCollector c;
    visitScenario(s, c);
    return c.keys;
  }();
  return info;
}

std::string num(const json& v, int prec) {
  if (!v.is_number()) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v.get<double>());
  return b;
}

/// A value for the parameter table: strings bare, numbers in their shortest form.
std::string valueText(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_array()) {
    std::string s;
    for (const auto& e : v) s += (s.empty() ? "" : ", ") + valueText(e);
    return "[" + s + "]";
  }
  return v.dump();
}

std::string readFile(const fs::path& p, bool& ok) {
  std::ifstream in(p, std::ios::binary);
  ok = static_cast<bool>(in);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string mimeOf(const std::string& file) {
  const std::string ext = fs::path(file).extension().string();
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".pdf") return "application/pdf";
  return "application/octet-stream";
}

constexpr const char* kStyle = R"(
body { font-family: -apple-system, "Segoe UI", "DejaVu Sans", Helvetica, Arial, sans-serif; margin: 0;
       color: #1d1d1f; background: #fafafa; line-height: 1.45; }
main { max-width: 1080px; margin: 0 auto; padding: 1.5em 2em 4em; background: #fff; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { border-bottom: 2px solid #ddd; padding-bottom: 0.2em; margin-top: 2em; }
h3 { margin-top: 1.6em; }
nav a { margin-right: 1em; }
.meta { color: #555; font-size: 0.92em; }
table { border-collapse: collapse; font-size: 0.88em; margin: 0.8em 0; }
th, td { border: 1px solid #ddd; padding: 0.3em 0.5em; vertical-align: top; }
th { background: #f1f3f5; text-align: left; }
td.num { text-align: right; white-space: nowrap; font-variant-numeric: tabular-nums; }
td.num .ours { font-weight: 600; display: block; }
td.num .paper { color: #777; display: block; font-size: 0.9em; }
tr.pidsat td:first-child, tr.robustpi td:first-child { font-weight: 600; }
.badge { display: inline-block; padding: 0.05em 0.5em; border-radius: 0.7em; font-weight: 600;
         font-size: 0.85em; white-space: nowrap; }
.holds { background: #d3f2dc; color: #116329; }
.fails { background: #fbd9d9; color: #8e1b1b; }
figure { margin: 1.2em 0 2em; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { color: #444; font-size: 0.9em; margin-top: 0.3em; }
.note { background: #fff4d6; border: 1px solid #e8cf7e; padding: 0.6em 0.9em; }
.wide { overflow-x: auto; }
.params td.same { color: #555; }
.params tr.differs td { background: #fffbea; }
.params td.key { font-family: monospace; white-space: nowrap; }
.params td.unit { white-space: nowrap; }
#broken-banner { display: none; background: #fbd9d9; border: 1px solid #d77; padding: 0.6em 0.9em; }
img.broken { outline: 4px solid #d33; }
)";

constexpr const char* kCheckScript = R"(
<script>
// Marks images that did not load (naturalWidth 0) for readers and for the headless-browser test.
window.addEventListener('load', function () {
  var imgs = document.images, broken = [];
  for (var i = 0; i < imgs.length; i++) {
    if (!imgs[i].complete || imgs[i].naturalWidth === 0) {
      broken.push(imgs[i].getAttribute('alt'));
      imgs[i].classList.add('broken');
    }
  }
  document.body.setAttribute('data-images', String(imgs.length));
  document.body.setAttribute('data-images-broken', String(broken.length));
  document.body.setAttribute('data-checked', 'yes');
  if (broken.length) {
    var b = document.getElementById('broken-banner');
    b.textContent = broken.length + ' figure(s) did not load: ' + broken.join(', ');
    b.style.display = 'block';
  }
});
</script>
)";

}  // namespace

std::string base64(const std::string& bytes) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) |
                       (static_cast<unsigned char>(bytes[i + 1]) << 8) | static_cast<unsigned char>(bytes[i + 2]);
    out += t[(v >> 18) & 63], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += t[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    out += t[(v >> 18) & 63], out += t[(v >> 12) & 63], out += "==";
  } else if (i + 2 == bytes.size()) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8);
    out += t[(v >> 18) & 63], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += '=';
  }
  return out;
}

std::string htmlEscape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string reportHtml(const ReportInput& in) {
  std::ostringstream o;
  const auto& cases = in.table4.at("cases");
  const auto& claims = in.table4.at("claims");
  int n_hold = 0;
  for (const auto& c : claims) n_hold += c["holds"].get<bool>();

  o << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
    << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
    << "<title>maglev: reproduction of the paper's Table 4</title>\n<style>" << kStyle << "</style>\n"
    << "</head>\n<body>\n<main>\n";
  o << "<h1>Robust adaptive levitation control: our Table 4 beside the paper's</h1>\n"
    << "<p class=\"meta\">Zhang, Wang and Ren, &ldquo;Robust Adaptive Control of Medium-low Speed Maglev "
       "Based on Magnetic Nonlinearity&rdquo;, J. Tongji Univ. 2024, 52(11):1776-1785. Reproduced by "
       "<code>maglev reproduce</code> (maglev " << MAGLEV_VERSION << "): eight runs in "
    << num(in.wall_seconds, 2) << " s wall with " << in.jobs << " parallel jobs";
  if (!in.overrides.empty()) {
    o << "; overrides applied to every case:";
    for (const auto& s : in.overrides) o << " <code>--set " << htmlEscape(s) << "</code>";
  }
  o << ". " << n_hold << " of " << claims.size() << " claims hold on our numbers.</p>\n";
  o << "<div id=\"broken-banner\"></div>\n";
  o << "<nav><a href=\"#table4\">Table 4</a><a href=\"#comfort\">Comfort</a><a href=\"#claims\">Claims</a><a href=\"#cases\">Figures by case</a>"
       "<a href=\"#model\">Model figures</a><a href=\"#parameters\">Scenario parameters</a></nav>\n";

  // ---- Table 4
  o << "<h2 id=\"table4\">Table 4</h2>\n<p>Each cell: <b>ours</b> above, the paper's below. Gap errors in mm at "
       "the front and rear control units of the leading levitation module (1L), over the metrics window; "
       "a<sub>m,RMS</sub> in m/s&sup2; W is the Sperling index of the car-body acceleration (GB/T 5599). "
       "Contacts: skid or rail contact episodes inside the metrics window (ours only).</p>\n";
  o << "<table class=\"t4\">\n<tr><th>case</th><th>controller</th><th>status</th><th>W</th><th>a<sub>m,RMS</sub></th>"
       "<th>max|e| front</th><th>max|e| rear</th><th>e<sub>RMS</sub> front</th><th>e<sub>RMS</sub> rear</th>"
       "<th>contacts</th></tr>\n";
  const std::vector<std::pair<const char*, int>> cols = {{"W", 2},           {"a_m_rms", 4},
                                                          {"max_e_front_mm", 4}, {"max_e_rear_mm", 4},
                                                          {"e_rms_front_mm", 4}, {"e_rms_rear_mm", 4}};
  for (const auto& c : cases) {
    const std::string ctrl = c.value("controller", "");
    o << "<tr class=\"" << (ctrl == "PIDSAT" ? "pidsat" : "robustpi") << "\"><td>" << htmlEscape(c.value("case", ""))
      << "</td><td>" << htmlEscape(ctrl) << "</td><td>" << htmlEscape(c.value("status", "")) << "</td>";
    for (const auto& [k, prec] : cols)
      o << "<td class=\"num\"><span class=\"ours\">" << num(c.value(k, json()), prec) << "</span><span class=\"paper\">"
        << num(c["paper"].value(k, json()), prec) << "</span></td>";
    o << "<td class=\"num\">" << c.value("contacts", 0) << "</td></tr>\n";
  }
  o << "</table>\n";

  // ---- Ride comfort (SPEC 13): ours only
  o << "<h2 id=\"comfort\">Ride comfort (ISO 2631, EN 12299)</h2>\n<p>Ours only: the paper reports Sperling's W "
       "alone. The car body's vertical acceleration at its centre (N<sub>z</sub> also at its ends, x = &plusmn;7.1 m), "
       "curve acceleration subtracted as for W, weighted with W<sub>k</sub> (ISO 2631-1) and W<sub>b</sub> "
       "(EN 12299): a<sub>w</sub> the weighted RMS and MTVV the largest 1-s running RMS in m/s&sup2;, VDV in "
       "m/s<sup>1.75</sup>, N<sub>z</sub> = 6 a<sub>Wb,95</sub> over 5-s blocks (the vertical part of EN 12299's "
       "comfort index N<sub>MV</sub> only; &lt; 1 very comfortable, 1-2 comfortable). docs/formats.md 3.6.</p>\n";
  o << "<table class=\"comfort\">\n<tr><th>case</th><th>controller</th><th>a<sub>w</sub> W<sub>k</sub></th>"
       "<th>a<sub>w</sub> W<sub>b</sub></th><th>MTVV W<sub>k</sub></th><th>VDV W<sub>k</sub></th>"
       "<th>crest W<sub>k</sub></th><th>N<sub>z</sub> centre</th><th>N<sub>z</sub> front end</th>"
       "<th>N<sub>z</sub> rear end</th></tr>\n";
  for (const auto& c : cases) {
    const json comfort = c.value("comfort", json());
    auto val = [&](const char* point, const char* k, int prec) {
      if (!comfort.is_object() || !comfort.contains(point)) return std::string("n/a");
      return num(comfort[point].value(k, json()), prec);
    };
    o << "<tr><td>" << htmlEscape(c.value("case", "")) << "</td><td>" << htmlEscape(c.value("controller", ""))
      << "</td>";
    for (const auto& [point, k, prec] : {std::tuple{"center", "a_wk", 4}, {"center", "a_wb", 4},
                                         {"center", "mtvv_wk", 4}, {"center", "vdv_wk", 4},
                                         {"center", "crest_wk", 2}, {"center", "n_z", 3},
                                         {"front_end", "n_z", 3}, {"rear_end", "n_z", 3}})
      o << "<td class=\"num\">" << val(point, k, prec) << "</td>";
    o << "</tr>\n";
  }
  o << "</table>\n";

  // ---- Claims
  o << "<h2 id=\"claims\">The paper's claims, checked on our numbers</h2>\n<table>\n"
       "<tr><th>verdict</th><th>claim</th><th>the numbers behind it</th></tr>\n";
  for (const auto& c : claims) {
    const bool holds = c["holds"].get<bool>();
    o << "<tr><td><span class=\"badge " << (holds ? "holds\">holds" : "fails\">does not hold") << "</span></td><td>"
      << htmlEscape(c.value("name", "")) << "</td><td>" << htmlEscape(c.value("detail", "")) << "</td></tr>\n";
  }
  o << "</table>\n<p class=\"meta\">docs/reproduction.md discusses why our numbers differ from the paper's.</p>\n";

  // ---- Figures
  auto figureHtml = [&](const Figure& f) {
    bool ok = false;
    const std::string bytes = readFile(fs::path(in.figures_dir) / f.file, ok);
    o << "<figure id=\"fig-" << htmlEscape(f.set + "-" + f.kind) << "\">\n";
    if (!ok || bytes.empty()) {
      o << "<p class=\"note\">Figure file " << htmlEscape(f.file) << " could not be read.</p>\n";
    } else {
      o << "<img alt=\"" << htmlEscape(f.file) << "\" src=\"data:" << mimeOf(f.file) << ";base64,"
        << base64(bytes) << "\">\n";
    }
    o << "<figcaption><b>" << htmlEscape(f.title) << ".</b> " << htmlEscape(f.caption) << " <span class=\"meta\">("
      << htmlEscape(f.file) << ")</span></figcaption>\n</figure>\n";
  };
  o << "<h2 id=\"cases\">Figures by case</h2>\n";
  if (!in.figures_note.empty()) o << "<p class=\"note\">" << htmlEscape(in.figures_note) << "</p>\n";
  std::vector<std::string> sets;
  for (const auto& f : in.figures)
    if (f.set != "model" && std::find(sets.begin(), sets.end(), f.set) == sets.end()) sets.push_back(f.set);
  if (!sets.empty()) {
    o << "<p>PIDSAT in red, RobustPI in blue, overlaid. Grey: the time before the metrics window (the magnet "
         "lifts off the skids there), not counted in the metrics.</p>\n<p>";
    for (const auto& s : sets) o << "<a href=\"#case-" << htmlEscape(s) << "\">" << htmlEscape(s) << "</a> &middot; ";
    o << "</p>\n";
  }
  for (const auto& s : sets) {
    o << "<h3 id=\"case-" << htmlEscape(s) << "\">" << htmlEscape(s) << "</h3>\n";
    for (std::size_t i = 0; i < in.case_files.size(); ++i)
      if (in.case_files[i].rfind(s + "_", 0) == 0) {
        o << "<p class=\"meta\">" << htmlEscape(describeCase(in.scenarios[i])) << ".</p>\n";
        break;
      }
    for (const auto& f : in.figures)
      if (f.set == s) figureHtml(f);
  }
  o << "<h2 id=\"model\">Model figures</h2>\n";
  bool any_model = false;
  for (const auto& f : in.figures)
    if (f.set == "model") figureHtml(f), any_model = true;
  if (!any_model) o << "<p class=\"note\">No model figures.</p>\n";

  // ---- Parameters
  o << "<h2 id=\"parameters\">Scenario parameters</h2>\n<p>Every key of the eight resolved scenarios "
       "(docs/formats.md). Rows where the cases differ are highlighted; a single value spans the row "
       "when all eight agree; hover over a key for its meaning.</p>\n<div class=\"wide\"><table class=\"params\">\n<tr><th>key</th><th>unit</th>";
  for (const auto& f : in.case_files) o << "<th>" << htmlEscape(f) << "</th>";
  o << "</tr>\n";
  for (const auto& k : keyInfo()) {
    std::vector<std::string> vals;
    for (const auto& sc : in.scenarios) {
      try {
        vals.push_back(valueText(getValue(sc, k.key)));
      } catch (const std::exception&) {
        vals.push_back("?");
      }
    }
    bool same = true;
    for (const auto& v : vals) same = same && v == vals.front();
    o << "<tr" << (same ? "" : " class=\"differs\"") << "><td class=\"key\" title=\"" << htmlEscape(k.doc) << "\">"
      << htmlEscape(k.key) << "</td><td class=\"unit\">" << htmlEscape(k.unit) << "</td>";
    if (same && !vals.empty()) {
      o << "<td class=\"same\" colspan=\"" << vals.size() << "\">" << htmlEscape(vals.front()) << "</td>";
    } else {
      for (const auto& v : vals) o << "<td>" << htmlEscape(v) << "</td>";
    }
    o << "</tr>\n";
  }
  o << "</table></div>\n</main>\n" << kCheckScript << "</body>\n</html>\n";
  return o.str();
}

}  // namespace maglev::report
