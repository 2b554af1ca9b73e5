#include "maglev/track/track.h"

#include "maglev/simd.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <deque>
#include <exception>
#include <future>
#include <mutex>
#include <numbers>
#include <thread>
#include <stdexcept>
#include <utility>
#include <vector>

namespace maglev::track {

VerticalCurve::VerticalCurve(const CurveParams& p)
    : enabled_(p.type == "vertical"),
      s0_(p.start),
      s1_(p.start + p.transition_length),
      s2_(p.start + p.transition_length + p.grade_length),
      s3_(p.start + 2.0 * p.transition_length + p.grade_length),
      radius_(p.radius),
      grade_(p.transition_length / p.radius) {
  const double lt = p.transition_length;
  h1_ = lt * lt / (2.0 * radius_);
  h2_ = h1_ + grade_ * p.grade_length;
  h3_ = h2_ + grade_ * lt - lt * lt / (2.0 * radius_);
}

void onsetWeight(double s, double length, double& w, double& dw) {
  if (s < 0.0) {
    w = dw = 0.0;
  } else if (length <= 0.0 || s >= length) {
    w = 1.0, dw = 0.0;
  } else {
    const double a = std::numbers::pi * s / length;
    w = 0.5 * (1.0 - std::cos(a));
    dw = 0.5 * std::numbers::pi / length * std::sin(a);
  }
}

namespace {

/// Per-process memo of synthesis results (the last few of each kind), because reproduce and
/// sweeps build the same profile for several runs; the result is identical either way. A value
/// being made by one thread is waited for by the others, not made twice.
template <class T, class Make>
T cached(const RandomProfileSpec& spec, double lo, double hi, const std::atomic<bool>* stop,
         const Make& make) {
  using Key = std::vector<double>;
  using Entry = std::shared_future<T>;
  const Key key{spec.A_v,  spec.Omega_c, spec.Omega_r, spec.lambda_min,
                spec.lambda_max, static_cast<double>(spec.bands),
                static_cast<double>(spec.seed >> 32), static_cast<double>(spec.seed & 0xffffffffu),
                spec.grid, spec.peak, lo, hi};
  static std::mutex mu;
  static std::deque<std::pair<Key, Entry>> cache;
  for (;;) {
    std::promise<T> promise;
    Entry entry;
    bool mine = false;
    {
      std::lock_guard<std::mutex> lock(mu);
      for (const auto& e : cache)
        if (e.first == key) entry = e.second;
      if (!entry.valid()) {
        entry = promise.get_future().share();
        cache.emplace_back(key, entry);
        if (cache.size() > 8) cache.pop_front();
        mine = true;
      }
    }
    if (!mine) {
      try {
        return entry.get();  // made (or being made) by another run; rethrows its error
      } catch (const SynthesisStopped&) {
        if (stop && stop->load()) throw;
        continue;  // the run making it was stopped, not this one: make it here
      }
    }
    try {
      T value = make();
      promise.set_value(value);
      return value;
    } catch (const SynthesisStopped&) {
      // Not remembered: a stopped synthesis is no result (the next run makes it again).
      {
        std::lock_guard<std::mutex> lock(mu);
        for (auto it = cache.begin(); it != cache.end(); ++it)
          if (it->first == key) {
            cache.erase(it);
            break;
          }
      }
      promise.set_exception(std::current_exception());
      throw;
    } catch (...) {
      promise.set_exception(std::current_exception());
      throw;
    }
  }
}

std::shared_ptr<const SampledProfile> cachedProfile(const RandomProfileSpec& spec, double lo,
                                                    double hi, const std::atomic<bool>* stop) {
  return cached<std::shared_ptr<const SampledProfile>>(spec, lo, hi, stop, [&] {
    SampledProfile p = synthesizeRandomProfile(spec, lo, hi, stop);
    p.interleave();  // the vehicle's probe reads it with one load per coil position
    return std::make_shared<const SampledProfile>(std::move(p));
  });
}

/// A streamed profile's scale: one synthesis pass over the whole track, on all cores.
double cachedScale(const RandomProfileSpec& spec, double lo, double hi,
                   const std::atomic<bool>* stop) {
  return cached<double>(spec, lo, hi, stop, [&] {
    // The pass uses the cores, shared among the passes running at once (sweep and reproduce
    // workers building different long tracks), so that k passes start hw threads between them,
    // not k x hw. The scale does not depend on the number of threads (the same bits).
    static std::atomic<unsigned> running{0};
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    const unsigned now = running.fetch_add(1) + 1;
    struct Leave {
      std::atomic<unsigned>& n;
      ~Leave() { n.fetch_sub(1); }
    } leave{running};
    return profileScale(spec, lo, hi, std::max(1u, hw / now), stop);
  });
}

}  // namespace

Track::Track(const TrackParams& p, double s_min, double s_max, std::size_t whole_limit,
             const std::atomic<bool>* stop)
    : speed_(p.speed),
      start_time_(p.start_time),
      start_position_(p.start_position),
      amplitude_(p.irregularity.amplitude),
      wavenumber_(2.0 * std::numbers::pi / p.irregularity.wavelength),
      onset_(p.irregularity.onset_length),
      independent_(p.irregularity.rails == "independent"),
      curve_(p.curve) {
  const auto& ir = p.irregularity;
  if (ir.type == "none") {
    kind_ = Kind::none;
  } else if (ir.type == "sine") {
    kind_ = Kind::sine;
  } else if (ir.type == "random") {
    kind_ = Kind::random;
    RandomProfileSpec spec{ir.psd_av, ir.psd_omega_c, ir.psd_omega_r, ir.wavelength_min,
                           ir.wavelength_max, static_cast<int>(ir.bands),
                           static_cast<std::uint64_t>(ir.seed), ir.grid, ir.amplitude};
    // Irregularity is zero at s < 0; sample what the coils traverse (one grid cell of margin).
    const double lo = std::max(0.0, s_min - ir.grid);
    const double hi = std::max(lo + 2.0 * ir.grid, s_max + ir.grid);
    // Short tracks: the whole profile, shared by the runs of a process; long ones: streamed
    // (the same values), in memory that does not grow with the run.
    const bool whole = ProfileSynth::nodesFor(spec, lo, hi) <= whole_limit;
    auto make = [&](int side) {
      if (whole) {
        profile_[side] = cachedProfile(spec, lo, hi, stop);
      } else {
        stream_[side].emplace(spec, lo, hi, cachedScale(spec, lo, hi, stop));
      }
    };
    make(0);
    if (independent_) {
      // The right rail's phases come from a derived seed (documented in docs/model.md).
      spec.seed = static_cast<std::uint64_t>(ir.seed) ^ 0x9E3779B97F4A7C15ULL;
      make(1);
    }
  } else {
    throw std::invalid_argument("unknown irregularity type '" + ir.type + "'");
  }
}

void Track::irregularity(int side, double s, double& z, double& dz_ds) const {
  if (!std::isfinite(s)) {  // propagated, not read as a position without irregularity
    z = dz_ds = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  if (s < 0.0 || kind_ == Kind::none) {
    z = dz_ds = 0.0;
    return;
  }
  double r = 0.0, dr = 0.0;
  if (kind_ == Kind::sine) {
    // The same sine under both rails (a sine has no independent realisation).
    const double a = wavenumber_ * s;
    r = amplitude_ * std::sin(a);
    dr = amplitude_ * wavenumber_ * std::cos(a);
  } else {
    const int k = independent_ ? side : 0;
    r = stream_[k] ? stream_[k]->eval(s, &dr) : profile_[k]->eval(s, &dr);
  }
  taper(s, r, dr);
  z = r, dz_ds = dr;
}

void Track::rail(int side, double s, double& z, double& dz_ds) const {
  irregularity(side, s, z, dz_ds);
  addCurve(s, z, dz_ds);
}

RailProbe::RailProbe(const Track& trk, std::span<const double> offsets, int side)
    : track_(trk), side_(side), offset_(offsets.begin(), offsets.end()) {
  sin_o_.resize(offset_.size());
  cos_o_.resize(offset_.size());
  for (std::size_t i = 0; i < offset_.size(); ++i) {
    sin_o_[i] = std::sin(track_.wavenumber_ * offset_[i]);
    cos_o_[i] = std::cos(track_.wavenumber_ * offset_[i]);
  }
  for (double o : offset_) min_offset_ = std::min(min_offset_, o);
  constexpr std::size_t kVector = 8;  // doubles in the widest vector the batch read is built for
  const std::size_t m = (offset_.size() + kVector - 1) / kVector * kVector;
  if (!offset_.empty() && m > offset_.size() && m <= kMaxPadded) {
    padded_ = offset_;
    padded_.resize(m, offset_.back());
  }
}

MAGLEV_TARGET_CLONES void RailProbe::eval(double pos, double* z, double* dz_ds) const {
  const std::size_t n = offset_.size();
  const Track& t = track_;
  switch (t.kind_) {
    case Track::Kind::none:
      for (std::size_t i = 0; i < n; ++i) z[i] = dz_ds[i] = 0.0;
      break;
    case Track::Kind::sine: {
      // sin(k (pos + o)) = sin(k pos) cos(k o) + cos(k pos) sin(k o), and the same for cos.
      const double a = t.wavenumber_ * pos, sa = std::sin(a), ca = std::cos(a);
      const double amp = t.amplitude_, amp_k = t.amplitude_ * t.wavenumber_;
      for (std::size_t i = 0; i < n; ++i) {
        z[i] = amp * (sa * cos_o_[i] + ca * sin_o_[i]);
        dz_ds[i] = amp_k * (ca * cos_o_[i] - sa * sin_o_[i]);
      }
      break;
    }
    case Track::Kind::random: {
      const int k = t.independent_ ? side_ : 0;
      // The batch read runs over padded_ points (a whole number of vectors: the last offset
      // repeated), so no point takes the scalar remainder loop; the padding is dropped.
      const std::size_t m = padded_.size();
      double zb[kMaxPadded], db[kMaxPadded];
      const bool pad = m > n;
      const double* off = pad ? padded_.data() : offset_.data();
      double* zo = pad ? zb : z;
      double* dzo = pad ? db : dz_ds;
      if (t.stream_[k]) {
        t.stream_[k]->evalAt(pos, off, pad ? m : n, zo, dzo);
      } else {
        t.profile_[k]->evalAt(pos, off, pad ? m : n, zo, dzo);
      }
      if (pad) {
        for (std::size_t i = 0; i < n; ++i) z[i] = zb[i], dz_ds[i] = db[i];
      }
      break;
    }
  }
  // As in Track::irregularity and Track::rail: zero before the track starts, the onset taper,
  // the vertical curve; nothing to do when every point is past the start and the onset and
  // there is no curve (most of a run).
  if (pos + min_offset_ >= (t.onset_ > 0.0 ? t.onset_ : 0.0) && !t.curve_.enabled()) return;
  for (std::size_t i = 0; i < n; ++i) {
    const double s = pos + offset_[i];
    if (s < 0.0) {
      z[i] = dz_ds[i] = 0.0;
    } else {
      t.taper(s, z[i], dz_ds[i]);
    }
    t.addCurve(s, z[i], dz_ds[i]);
  }
}

}  // namespace maglev::track
