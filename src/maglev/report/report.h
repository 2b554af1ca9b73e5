#pragma once
/// report.html of `maglev reproduce`: one self-contained page (no network, images embedded as
/// data URIs) with our Table 4 beside the paper's, the claims and their verdicts, every figure,
/// and the scenario parameters of the eight cases.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/io/scenario.h"
#include "maglev/report/figures.h"

namespace maglev::report {

struct ReportInput {
  nlohmann::json table4;                 ///< the content of table4.json
  std::vector<std::string> case_files;   ///< the cases' file stems, table4 order
  std::vector<Scenario> scenarios;       ///< the cases' resolved scenarios, same order
  std::vector<std::string> overrides;    ///< the --set overrides applied to every case
  std::string figures_dir;               ///< folder holding the figure files
  std::vector<Figure> figures;           ///< the figures, in the order they are shown
  std::string figures_note;              ///< non-empty: why there are no figures
  double wall_seconds = 0.0;             ///< wall time of the eight runs [s]
  unsigned jobs = 1;                     ///< parallel runs
};

/// RFC 4648 base64 of `bytes`.
std::string base64(const std::string& bytes);

/// Text with &, <, >, " escaped for HTML.
std::string htmlEscape(const std::string& text);

/// The page. Figures are read from figures_dir and embedded; a file that cannot be read is shown
/// as a visible note in its place. An inline script marks, after load, every image that did not
/// decode (`data-images`, `data-images-broken` on <body>, and a banner).
std::string reportHtml(const ReportInput& in);

}  // namespace maglev::report
