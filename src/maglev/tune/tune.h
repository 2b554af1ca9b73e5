#pragma once
/// Controller tuning (`maglev tune`, docs/tuning.md): decision variables are numeric scenario
/// keys with bounds; the objective is a weighted sum of run metrics averaged over a list of
/// scenarios (and seeds of their random tracks); constraints bound the linear margins of the
/// closed loop (analysis/design.h) and simulated outcomes (contacts, peak current, any metric).
/// NLopt minimises in two stages, a global one on the penalised objective then a local one with
/// the constraints; every evaluation runs its simulations on all cores, is deterministic, and is
/// appended to a journal, so that an interrupted tune resumes and ends with the same result.

#include <atomic>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/io/scenario.h"

namespace maglev::tune {

/// A bad tune file: what() names the file, the key and what is wrong.
struct TuneError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Variable {
  std::string key;       ///< a numeric scenario key
  double lower = 0.0, upper = 0.0;
  bool log = false;      ///< searched on a logarithmic scale (bounds > 0)
  std::string unit;
};

/// One tuning problem: a controller (its fixed overrides) and its variables.
struct Candidate {
  std::string name;
  std::vector<std::string> sets;
  std::vector<Variable> variables;
};

struct Term {
  std::string metric;  ///< a metrics.json figure (see tuneMetrics()), e.g. max_e_front_mm
  double weight = 1.0;
};

/// Bounds on a simulated metric (worst over the runs).
struct MetricBound {
  std::string metric;
  double max = 0.0;
};

struct Constraints {
  // Linear (the discrete closed loop at the operating point of every distinct scenario).
  double min_damping = NAN;          ///< smallest levitation-mode damping ratio [-]
  double max_sensitivity = NAN;      ///< largest peak sensitivity M_s over the units [-]
  double min_gain_margin_db = NAN;   ///< smallest gain margin over the units [dB]
  double min_gain_reduction_db = NAN;  ///< the loop must stay stable this far below nominal gain [dB]
  double min_phase_margin_deg = NAN;
  double min_delay_margin_ms = NAN;
  double max_crossover_hz = NAN;     ///< the highest gain crossover of any unit's loop [Hz]
  // Simulated (worst over every run).
  bool no_contact = false;           ///< no contact in any metrics window, no diverged run
  double max_peak_current = NAN;     ///< [A], any unit
  double max_peak_voltage = NAN;     ///< [V], needs the coil actuator (not yet in the model)
  std::vector<MetricBound> metrics;
  int count() const;                 ///< number of constraint functions
};

struct Stage {
  std::string algorithm;  ///< NLopt name without the prefix, e.g. GN_DIRECT_L, LN_COBYLA
  int evaluations = 0;
  double xtol = 1e-4;     ///< relative tolerance on the (scaled) variables
};

struct TuneSpec {
  std::string file, name;
  std::uint64_t seed = 1;
  int jobs = 0;  ///< parallel runs per evaluation; 0 = the machine's cores
  std::vector<std::string> scenarios;  ///< resolved paths
  std::vector<std::int64_t> seeds;     ///< track.irregularity.seed values of random-track scenarios
  std::vector<std::string> sets;       ///< overrides for every run
  std::vector<Term> terms;
  Constraints constraints;
  Stage global{"GN_DIRECT_L", 40, 1e-4}, local{"LN_COBYLA", 30, 1e-4};
  double penalty = 1000.0;             ///< global stage: objective + penalty * sum of violations
  std::vector<Candidate> candidates;
  std::string text;                    ///< the file's content (the journal's header hashes it)
};

/// Reads and checks a tune file (unknown keys, empty or reversed bounds, non-numeric keys,
/// unknown metrics, unknown algorithms): throws TuneError.
TuneSpec loadTune(const std::string& path);

/// The metric names a tune may use: metrics.json's top-level figures, "max_peak_current",
/// "max_time_at_limit" (over the units) and "units.UNIT.FIELD".
std::vector<std::string> tuneMetrics();

/// The result of one evaluation (one point of one candidate).
struct Evaluation {
  double objective = 0.0;
  std::vector<double> constraints;  ///< each <= 0 when satisfied (normalised)
  nlohmann::json details;           ///< per-run metrics and the linear figures
  bool interrupted = false;
};

/// A replacement for the simulations and the linear analysis (tests): (candidate, values).
using Evaluator = std::function<Evaluation(const Candidate&, const std::vector<double>&)>;

struct TuneOptions {
  std::string out_dir;
  int jobs = 0;                         ///< overrides the file's jobs when > 0
  long long max_evaluations = -1;       ///< stop (as interrupted) after this many new evaluations
  bool quiet = false;
  bool restart = false;                 ///< ignore (and replace) an existing journal
  const std::atomic<bool>* stop = nullptr;
  Evaluator evaluator;                  ///< empty: simulate
};

struct CandidateResult {
  std::string name;
  std::vector<double> start, best;
  double start_objective = NAN, best_objective = NAN;
  bool best_feasible = false, start_feasible = false;
  std::vector<double> best_constraints, start_constraints;
  long long evaluations = 0;
  nlohmann::json start_details, best_details;
};

struct TuneResult {
  std::vector<CandidateResult> candidates;
  bool interrupted = false;
  long long new_evaluations = 0, cached_evaluations = 0;
  double wall_time = 0.0;
};

/// Runs (or resumes) the tune; writes OUT/journal.jsonl as it goes, then OUT/tune.json,
/// OUT/trace.csv and OUT/comparison.md. Throws TuneError for a journal of another tune.
TuneResult runTune(const TuneSpec& spec, const TuneOptions& opt);

/// The scenario of one run of a candidate at values x (empty: the file's own values) on one
/// scenario file with a track seed (-1: the file's).
Scenario candidateScenario(const TuneSpec& spec, const Candidate& c, const std::vector<double>& x,
                           const std::string& scenario_file, std::int64_t seed);

}  // namespace maglev::tune
