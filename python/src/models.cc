/// The model functions of `maglev._core` over NumPy arrays (broadcasting, scalars in -> scalars
/// out): the levitation-force law (magnet/force.h), the eddy factor, the Sperling index
/// (metrics/sperling.h) and the track profiles (track/random_profile.h, track/track.h).

#include <pybind11/complex.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "convert.h"
#include "maglev/io/config.h"
#include "maglev/magnet/force.h"
#include "maglev/metrics/comfort.h"
#include "maglev/metrics/run_metrics.h"
#include "maglev/metrics/sperling.h"
#include "maglev/plant/single_point.h"
#include "maglev/plant/vehicle.h"
#include "maglev/track/random_profile.h"
#include "maglev/track/track.h"

namespace maglev::python {

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// A 1-D view of `a`, or ValueError naming `what`.
std::span<const double> vector1d(const Array& a, const char* what) {
  if (a.ndim() != 1)
    throw py::value_error(std::string(what) + " must be a 1-D array, got " +
                          std::to_string(a.ndim()) + " dimensions");
  return {a.data(), static_cast<std::size_t>(a.size())};
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// True if every argument is finite. The model functions give NaN for a NaN or infinite argument
/// (a position, a current or a limit read from infinity would be a plausible number that is not
/// one), and the flag functions raise ValueError (docs/python.md).
template <class... T>
bool allFinite(T... x) {
  return (std::isfinite(x) && ...);
}

/// ValueError naming the function when an argument of a flag function is not finite.
template <class... T>
void requireFinite(const char* who, T... x) {
  if (!allFinite(x...))
    throw py::value_error(std::string(who) + ": gap and current must be finite numbers");
}

metrics::SperlingMethod parseMethod(const std::string& name) {
  if (name == "single_fft") return metrics::SperlingMethod::single_fft;
  if (name == "segmented") return metrics::SperlingMethod::segmented;
  throw py::value_error("method: '" + name + "' is not one of 'single_fft', 'segmented'");
}

const char* modelName(magnet::ForceModel m) {
  switch (m) {
    case magnet::ForceModel::classic: return "classic";
    case magnet::ForceModel::saturation: return "saturation";
    case magnet::ForceModel::saturation_eddy: return "saturation+eddy";
  }
  return "?";
}

template <class Plant>
track::Track runTrackOf(const Scenario& sc, std::size_t whole_limit) {
  const double v = sc.track.speed, t0 = sc.track.start_time, x0 = sc.track.start_position;
  return track::Track(sc.track, x0 + v * (0.0 - t0) - Plant::reach(sc),
                      x0 + v * (sc.sim.duration - t0) + Plant::reach(sc), whole_limit);
}

}  // namespace

track::Track runTrack(const Scenario& sc, std::size_t whole_limit) {
  return sc.sim.plant == "vehicle" ? runTrackOf<plant::Vehicle>(sc, whole_limit)
                                   : runTrackOf<plant::SinglePoint>(sc, whole_limit);
}

void bindModels(py::module_& m) {
  using magnet::LevitationForce;

  py::class_<LevitationForce>(m, "ForceLaw", R"doc(The levitation force of one coil (docs/model.md 1).

ForceLaw(scenario=None, model=None): the force.* keys of `scenario` (defaults when None), with
force.model replaced by `model` ("classic" | "saturation" | "saturation+eddy") when given.
Every method takes scalars or NumPy arrays (broadcast) and returns the same shape.)doc")
      .def(py::init([](std::optional<Scenario> sc, std::optional<std::string> model) {
             Scenario s = sc ? *sc : Scenario{};
             if (model) setValue(s, "force.model", toml::value<std::string>(*model), "", 0);
             return LevitationForce(s.force);
           }),
           py::arg("scenario") = py::none(), py::arg("model") = py::none())
      .def("xi", py::vectorize([](const LevitationForce* f, double gap, double current) {
             return allFinite(gap, current) ? f->xi(gap, current) : kNaN;
           }),
           py::arg("gap"), py::arg("current"),
           "Saturation factor xi(delta, I) of eq. (4), not clamped; gap [m], current [A].")
      .def("force",
           py::vectorize([](const LevitationForce* f, double gap, double current, double phi) {
             return allFinite(gap, current, phi) ? f->force(gap, current, phi) : kNaN;
           }),
           py::arg("gap"), py::arg("current"), py::arg("phi") = 1.0,
           "Force [N] of one coil, eq. (6): xi phi k I^2 / delta^2 with the monotone envelope past "
           "the peak current, floored at 0; phi is the coil's eddy factor.")
      .def("peak_current", py::vectorize([](const LevitationForce* f, double gap) {
             return std::isfinite(gap) ? f->peakCurrent(gap) : kNaN;
           }),
           py::arg("gap"), "I_peak(delta) [A], the current maximising xi I^2 (inf for classic).")
      .def("equilibrium_current",
           py::vectorize([](const LevitationForce* f, double gap, double load, double phi) {
             if (!allFinite(gap, load, phi)) return kNaN;
             try {
               return f->equilibriumCurrent(gap, load, phi);
             } catch (const std::domain_error&) {
               return std::numeric_limits<double>::quiet_NaN();
             }
           }),
           py::arg("gap"), py::arg("load"), py::arg("phi") = 1.0,
           "Current [A] at which force(gap, I, phi) = load [N] (bisection); NaN where the load "
           "cannot be carried.")
      .def("deep_saturation", py::vectorize([](const LevitationForce* f, double gap, double current) {
             requireFinite("deep_saturation", gap, current);
             magnet::ForceFlags flags;
             f->force(gap, current, 1.0, &flags);
             return flags.deep_saturation;
           }),
           py::arg("gap"), py::arg("current"),
           "True where the current is past I_peak(gap) (the envelope is used): a deep_saturation "
           "event.")
      .def("out_of_fit", py::vectorize([](const LevitationForce* f, double gap, double current) {
             requireFinite("out_of_fit", gap, current);
             magnet::ForceFlags flags;
             f->force(gap, current, 1.0, &flags);
             return flags.out_of_fit;
           }),
           py::arg("gap"), py::arg("current"),
           "True where (gap, current) is outside the fit's declared domain: an out_of_fit event.")
      .def_property_readonly("k", &LevitationForce::k, "k = mu0 N^2 A / 4 [N m^2/A^2].")
      .def_property_readonly(
          "model", [](const LevitationForce& f) { return modelName(f.model()); },
          "classic | saturation | saturation+eddy.")
      .def("__repr__", [](const LevitationForce& f) {
        return std::string("<maglev.ForceLaw ") + modelName(f.model()) + ">";
      });

  m.def("eddy_factor_lead", py::vectorize([](double speed, double tau, double length) {
          return allFinite(speed, tau, length) ? magnet::eddyFactorLead(speed, tau, length) : kNaN;
        }),
        py::arg("speed"),
        py::arg("time_constant") = 3.5e-3, py::arg("coil_length") = 0.7,
        "Eddy factor of the leading coil, phi_lead(v) = 1 - (v tau/L)(1 - exp(-L/(v tau))), "
        "phi_lead(0) = 1; speed [m/s], time_constant tau [s], coil_length L [m].");

  // ---- Sperling --------------------------------------------------------------------------------
  m.def(
      "sperling_index",
      [](const Array& accel, double fs, double f_min, double f_max, const std::string& method) {
        return metrics::sperlingIndex(vector1d(accel, "accel"), fs, parseMethod(method), f_min,
                                      f_max);
      },
      py::arg("accel"), py::arg("fs"), py::arg("f_min") = 0.5, py::arg("f_max") = 40.0,
      py::arg("method") = "single_fft",
      "Sperling index W of a vertical acceleration record accel [m/s^2] sampled at fs [Hz] "
      "(GB/T 5599 weighting, band f_min..f_max Hz); method 'single_fft' (the runs' W) or "
      "'segmented' (5-s Hann segments).");
  m.def("sperling_weight", py::vectorize(&metrics::sperlingWeightVertical), py::arg("f"),
        "GB/T 5599 vertical weighting F(f), f [Hz].");
  m.def(
      "amplitude_spectrum",
      [](const Array& x, double fs) {
        metrics::Spectrum s = metrics::amplitudeSpectrum(vector1d(x, "x"), fs);
        return py::make_tuple(toNumpy(std::move(s.freq)), toNumpy(std::move(s.amplitude)));
      },
      py::arg("x"), py::arg("fs"),
      "(freq [Hz], amplitude) of x: mean removed, one rectangular FFT, A_i = 2|X_i|/N.");
  m.def("sperling_rating", &metrics::sperlingRating, py::arg("W"),
        "excellent < 2.5 <= good < 2.75 <= pass < 3 <= fail.");

  // ---- comfort (SPEC 13) -------------------------------------------------------------------------
  m.def(
      "comfort",
      [](const Array& accel, double fs) {
        const auto x = vector1d(accel, "accel");
        if (x.size() < 4) throw py::value_error("comfort: need at least 4 samples");
        return toPython(metrics::comfortPointJson(x, fs));
      },
      py::arg("accel"), py::arg("fs"),
      "ISO 2631 / EN 12299 ride comfort of a vertical acceleration record accel [m/s^2] sampled "
      "at fs [Hz], as metrics.json's comfort.center: a_wk, a_wb (weighted RMS), mtvv_wk, "
      "mtvv_wb (largest 1-s running RMS), vdv_wk, vdv_wb (VDV, m/s^1.75), crest_wk, crest_wb, "
      "a_wb_95, n_z (= 6 a_Wb,95 over 5-s blocks; None without one), n_z_blocks, n_z_rating.");
  m.def(
      "weighting",
      [](const py::array_t<double, py::array::forcecast>& f, const std::string& name,
         std::optional<double> fs) {
        const auto w = metrics::weightingOf(name);
        return py::vectorize([w, fs](double hz) {
          return fs ? metrics::weightingResponseSampled(w, hz, *fs) : metrics::weightingResponse(w, hz);
        })(f);
      },
      py::arg("f"), py::arg("weighting") = "Wk", py::arg("fs") = py::none(),
      "Complex frequency response of the Wk or Wb weighting at f [Hz] (SPEC 13): the analog "
      "transfer function, or with fs [Hz] the realised discrete filter's (impulse invariance). "
      "abs() of it is the weighting factor.");
  m.def(
      "weighted",
      [](const Array& accel, double fs, const std::string& name) {
        const auto x = vector1d(accel, "accel");
        return toNumpy(metrics::weightedSignal(x, fs, metrics::weightingOf(name)));
      },
      py::arg("accel"), py::arg("fs"), py::arg("weighting") = "Wk",
      "The Wk- or Wb-weighted signal of accel sampled at fs [Hz], as the comfort figures see it "
      "(the record taken as periodic: no start-up transient).");

  // ---- track -----------------------------------------------------------------------------------
  py::class_<track::SampledProfile>(m, "SampledProfile",
                                    "A track profile on a uniform grid with its exact slope, read by "
                                    "cubic Hermite interpolation.")
      .def_readonly("s0", &track::SampledProfile::s0, "first node [m]")
      .def_readonly("ds", &track::SampledProfile::ds, "grid spacing [m]")
      .def_property_readonly(
          "s",
          [](const track::SampledProfile& p) {
            std::vector<double> s(p.z.size());
            for (std::size_t i = 0; i < s.size(); ++i) s[i] = p.s0 + static_cast<double>(i) * p.ds;
            return toNumpy(std::move(s));
          },
          "node positions s_i = s0 + i ds [m]")
      .def_property_readonly(
          "z", [](const track::SampledProfile& p) { return toNumpy(std::vector<double>(p.z)); },
          "z(s_i) [m]")
      .def_property_readonly(
          "dz", [](const track::SampledProfile& p) { return toNumpy(std::vector<double>(p.dz)); },
          "dz/ds(s_i) [-]")
      .def("__len__", [](const track::SampledProfile& p) { return p.z.size(); })
      .def("__call__", py::vectorize([](const track::SampledProfile* p, double s) {
             return p->eval(s, nullptr);
           }),
           py::arg("s"), "z(s) [m] by cubic Hermite interpolation (0 outside the grid).")
      .def("slope", py::vectorize([](const track::SampledProfile* p, double s) {
             double dz = 0.0;
             p->eval(s, &dz);
             return dz;
           }),
           py::arg("s"), "dz/ds(s) [-] of the interpolant.");

  const track::RandomProfileSpec d{};
  m.def(
      "random_profile",
      [](double s_begin, double s_end, double A_v, double Omega_c, double Omega_r,
         double lambda_min, double lambda_max, int bands, std::uint64_t seed, double grid,
         double peak, double max_terms) {
        const track::RandomProfileSpec spec{A_v,   Omega_c, Omega_r, lambda_min, lambda_max,
                                            bands, seed,    grid,    peak};
        // Bounded as a run's track.irregularity.max_terms bounds its setup, and stopped by Ctrl-C.
        const double terms = static_cast<double>(track::ProfileSynth::nodesFor(spec, s_begin, s_end)) *
                             static_cast<double>(bands);
        if (!(terms <= max_terms))
          throw py::value_error("random_profile: " + std::to_string(terms) + " grid node x band terms, more "
                                "than max_terms = " + std::to_string(max_terms) + "; raise max_terms to allow it");
        return interruptible<track::SampledProfile>([&](const std::atomic<bool>* stop) {
          return track::synthesizeRandomProfile(spec, s_begin, s_end, stop);
        });
      },
      py::arg("s_begin"), py::arg("s_end"), py::kw_only(), py::arg("A_v") = d.A_v,
      py::arg("Omega_c") = d.Omega_c, py::arg("Omega_r") = d.Omega_r,
      py::arg("lambda_min") = d.lambda_min, py::arg("lambda_max") = d.lambda_max,
      py::arg("bands") = d.bands, py::arg("seed") = d.seed, py::arg("grid") = d.grid,
      py::arg("peak") = d.peak, py::arg("max_terms") = Scenario{}.track.irregularity.max_terms,
      "Random irregularity over [s_begin, s_end] m: German low-disturbance PSD by harmonic "
      "superposition (phases from std::mt19937_64(seed)), sampled on `grid` with its slope, "
      "scaled so max|z| = peak (peak <= 0: unscaled). As a run's track.irregularity.type = "
      "\"random\" for the same range. ValueError when grid nodes x bands exceeds max_terms; "
      "Ctrl-C stops it.");
  m.def("german_low_psd", py::vectorize([](double omega, double av, double oc, double orr) {
          return allFinite(omega, av, oc, orr) ? track::germanLowPsd(omega, av, oc, orr) : kNaN;
        }),
        py::arg("Omega"),
        py::arg("A_v") = d.A_v, py::arg("Omega_c") = d.Omega_c, py::arg("Omega_r") = d.Omega_r,
        "S(Omega) = A_v Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2)) [m^2/(rad/m)].");
  m.def(
      "natural_rms",
      [](double A_v, double Omega_c, double Omega_r, double lambda_min, double lambda_max,
         int bands) {
        track::RandomProfileSpec spec;
        spec.A_v = A_v, spec.Omega_c = Omega_c, spec.Omega_r = Omega_r;
        spec.lambda_min = lambda_min, spec.lambda_max = lambda_max, spec.bands = bands;
        return track::naturalRms(spec);
      },
      py::kw_only(), py::arg("A_v") = d.A_v, py::arg("Omega_c") = d.Omega_c,
      py::arg("Omega_r") = d.Omega_r, py::arg("lambda_min") = d.lambda_min,
      py::arg("lambda_max") = d.lambda_max, py::arg("bands") = d.bands,
      "Unscaled RMS sqrt(sum S dOmega) [m] of the superposition.");
  m.def(
      "rail_profile",
      [](const Scenario& sc, const Array& s, const std::string& side, const std::string& part) {
        validateScenario(sc, "");
        const int side_index = side == "left" ? 0 : side == "right" ? 1 : -1;
        if (side_index < 0) throw py::value_error("side: '" + side + "' is not 'left' or 'right'");
        if (part != "rail" && part != "irregularity" && part != "geometry")
          throw py::value_error("part: '" + part + "' is not one of 'rail', 'irregularity', 'geometry'");
        // The whole profile even for a long track: queries come in any order (a streamed
        // profile would make a block per miss); the values are the same either way.
        const track::Track trk = runTrack(sc, std::numeric_limits<std::size_t>::max());
        py::array_t<double> z(s.request().shape), dz(s.request().shape);
        const double* in = s.data();
        double* zo = z.mutable_data();
        double* dzo = dz.mutable_data();
        for (py::ssize_t i = 0; i < s.size(); ++i) {
          if (!std::isfinite(in[i])) {  // NaN, not "no irregularity there"
            zo[i] = dzo[i] = kNaN;
          } else if (part == "rail") {
            trk.rail(side_index, in[i], zo[i], dzo[i]);
          } else if (part == "irregularity") {
            trk.irregularity(side_index, in[i], zo[i], dzo[i]);
          } else {
            double curvature = 0.0;
            trk.geometry(in[i], zo[i], dzo[i], curvature);
          }
        }
        return py::make_tuple(z, dz);
      },
      py::arg("scenario"), py::arg("s"), py::arg("side") = "left", py::arg("part") = "rail",
      "(z, dz/ds) of the scenario's track at positions s [m], z down [m]: part 'rail' (what the "
      "coils see: -h(s) + onset * irregularity), 'irregularity' or 'geometry' (-h(s)); the "
      "random profile is the one a run of the scenario samples.");
}

}  // namespace maglev::python
