#pragma once
/// Track input (SPEC 6): vertical-curve elevation plus irregularity (none, sine, random),
/// evaluated at any longitudinal track position s, per rail side.

#include <cstddef>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "maglev/io/scenario.h"
#include "maglev/track/random_profile.h"

namespace maglev::track {

/// Railway parabolic vertical curve: level, sag (h'' = +1/R), grade, crest (h'' = -1/R), level.
class VerticalCurve {
 public:
  explicit VerticalCurve(const CurveParams& p);
  /// Elevation h [m] (up positive), grade h' [-] and curvature h'' [1/m] at track position s.
  /// Inline: called per coil and spring position at every distinct time of a vehicle run.
  void eval(double s, double& h, double& dh, double& ddh) const;
  bool enabled() const { return enabled_; }
  /// Constant grade of the middle section, L_t / R [-].
  double grade() const { return grade_; }

 private:
  bool enabled_;
  double s0_, s1_, s2_, s3_, radius_, grade_, h1_, h2_, h3_;
};

inline void VerticalCurve::eval(double s, double& h, double& dh, double& ddh) const {
  if (!enabled_ || s < s0_) {
    h = dh = ddh = 0.0;
  } else if (s < s1_) {
    const double u = s - s0_;
    h = u * u / (2.0 * radius_), dh = u / radius_, ddh = 1.0 / radius_;
  } else if (s < s2_) {
    h = h1_ + grade_ * (s - s1_), dh = grade_, ddh = 0.0;
  } else if (s < s3_) {
    const double u = s - s2_;
    h = h2_ + grade_ * u - u * u / (2.0 * radius_), dh = grade_ - u / radius_,
    ddh = -1.0 / radius_;
  } else {
    h = h3_, dh = 0.0, ddh = 0.0;
  }
}

/// Raised-cosine onset w(s) = (1 - cos(pi s / L))/2 on [0, L), 1 after, 0 before (SPEC 6).
void onsetWeight(double s, double length, double& w, double& dw);

/// The rail under a coil, in the z-down frame: z_r(s) = -h(s) + w(s) * irregularity(s).
/// Not to be shared between threads: with a streamed random profile its const reads fill the
/// profile's window (a copy is independent; whole profiles are shared read-only between Tracks).
class Track {
 public:
  /// Random profiles of at most this many grid nodes (1 cm: 10.5 km) are synthesised whole and
  /// shared by the process's runs; longer ones are streamed (StreamedProfile: the same values,
  /// 128 KB per rail, one more synthesis pass for the scale).
  static constexpr std::size_t kWholeProfileNodes = std::size_t{1} << 20;
  /// `s_min`, `s_max`: the track positions the run's coils traverse (for the random profile).
  /// `whole_limit`: see kWholeProfileNodes (tests lower it). `stop` (optional) is polled while
  /// the random profile is made: set, the constructor throws SynthesisStopped.
  Track(const TrackParams& p, double s_min, double s_max,
        std::size_t whole_limit = kWholeProfileNodes, const std::atomic<bool>* stop = nullptr);
  /// Whether side's random profile is streamed rather than held whole.
  bool streamed(int side) const { return stream_[independent_ ? side : 0].has_value(); }

  /// Rail position z_r [m] (z down) and slope dz_r/ds at track position s on `side`
  /// (0 = left, 1 = right).
  void rail(int side, double s, double& z, double& dz_ds) const;
  /// Irregularity only (no elevation), with its slope.
  void irregularity(int side, double s, double& z, double& dz_ds) const;
  /// Geometry only: z_geo = -h(s), its slope and its curvature -h''(s).
  void geometry(double s, double& z, double& dz_ds, double& d2z_ds2) const;

  /// Track position of the reference point at time t: x(t) = x_0 + v (t - t_track) (with
  /// x_0 = 0, the default, the same double as v (t - t_track): adding +0.0 is exact).
  double position(double t) const { return start_position_ + speed_ * (t - start_time_); }
  double startPosition() const { return start_position_; }
  double speed() const { return speed_; }
  const VerticalCurve& curve() const { return curve_; }

 private:
  friend class RailProbe;
  enum class Kind { none, sine, random };
  /// The onset taper (SPEC 6) applied to an irregularity value r and slope dr at s >= 0.
  void taper(double s, double& r, double& dr) const {
    if (s >= onset_) return;  // past the onset (or none): weight 1
    double w, dw;
    onsetWeight(s, onset_, w, dw);
    const double r0 = r, dr0 = dr;
    r = w * r0;
    dr = dw * r0 + w * dr0;
  }
  /// Adds the vertical curve's rail position and slope at s (nothing without a curve).
  void addCurve(double s, double& z, double& dz_ds) const {
    if (!curve_.enabled()) return;
    double zg, dzg, d2;
    geometry(s, zg, dzg, d2);
    z = zg + z;
    dz_ds = dzg + dz_ds;
  }
  Kind kind_;
  double speed_, start_time_, start_position_;
  double amplitude_, wavenumber_, onset_;
  bool independent_;
  VerticalCurve curve_;
  std::shared_ptr<const SampledProfile> profile_[2];
  std::optional<StreamedProfile> stream_[2];
};

inline void Track::geometry(double s, double& z, double& dz_ds, double& d2z_ds2) const {
  double h, dh, ddh;
  curve_.eval(s, h, dh, ddh);
  z = -h, dz_ds = -dh, d2z_ds2 = -ddh;
}

/// The rail of one side at a fixed set of offsets o_i from a moving reference point (a vehicle's
/// coil positions), evaluated together: z_i = rail(side, pos + o_i) up to rounding. The
/// irregularity kind is decided once per call, not per point; for a sine, sin/cos of k o_i are
/// precomputed so that a call costs one sincos instead of one per point (angle addition), and
/// the onset weight is evaluated only at points inside the onset length.
class RailProbe {
 public:
  RailProbe(const Track& trk, std::span<const double> offsets, int side);
  /// z[i] [m] and dz_ds[i] [-] at track positions pos + offset i.
  void eval(double pos, double* z, double* dz_ds) const;
  std::size_t size() const { return offset_.size(); }

 private:
  static constexpr std::size_t kMaxPadded = 64;
  const Track& track_;
  int side_;
  std::vector<double> offset_, sin_o_, cos_o_;
  std::vector<double> padded_;  ///< offsets padded to a multiple of 8 (empty: not padded)
  double min_offset_ = std::numeric_limits<double>::infinity();  ///< the smallest offset
};

}  // namespace maglev::track
