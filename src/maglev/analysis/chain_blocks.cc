#include "maglev/analysis/chain_blocks.h"

#include <cmath>
#include <stdexcept>
#include <vector>

namespace maglev::analysis {

namespace {

/// A static gain from `in` to `out`.
Lti gain(const std::string& in, const std::string& out, double k, double ts) {
  Lti g;
  g.ts = ts;
  g.a.resize(0, 0), g.b.resize(0, 1), g.c.resize(1, 0);
  g.d = Eigen::MatrixXd::Constant(1, 1, k);
  g.inputs = {in}, g.outputs = {out};
  return g;
}

/// First-order low-pass with discrete pole `a` (y_n = a y_{n-1} + (1 - a) u_n: the state is
/// y_{n-1}), or its continuous lag with the pole ln(a) / T_s.
Lti lowPass(const std::string& in, const std::string& out, double a, const std::string& state,
            const std::string& group, bool discrete, double ts) {
  Lti f;
  f.ts = discrete ? ts : 0.0;
  f.inputs = {in}, f.outputs = {out};
  f.states = {state}, f.state_groups = {group};
  if (discrete) {
    f.a = Eigen::MatrixXd::Constant(1, 1, a);
    f.b = Eigen::MatrixXd::Constant(1, 1, 1.0 - a);
    f.c = Eigen::MatrixXd::Constant(1, 1, a);
    f.d = Eigen::MatrixXd::Constant(1, 1, 1.0 - a);
  } else {
    const double w = -std::log(a) / ts;
    f.a = Eigen::MatrixXd::Constant(1, 1, -w);
    f.b = Eigen::MatrixXd::Constant(1, 1, w);
    f.c = Eigen::MatrixXd::Constant(1, 1, 1.0);
    f.d = Eigen::MatrixXd::Zero(1, 1);
  }
  return f;
}

/// `d` samples of delay (a shift register), or a first-order Pade approximation of d T_s.
Lti delayLine(const std::string& in, const std::string& out, int d, const std::string& state,
              const std::string& group, bool discrete, double ts) {
  Lti l;
  l.ts = discrete ? ts : 0.0;
  l.inputs = {in}, l.outputs = {out};
  if (discrete) {
    l.a = Eigen::MatrixXd::Zero(d, d);
    for (int k = 1; k < d; ++k) l.a(k, k - 1) = 1.0;
    l.b = Eigen::MatrixXd::Zero(d, 1), l.b(0, 0) = 1.0;
    l.c = Eigen::MatrixXd::Zero(1, d), l.c(0, d - 1) = 1.0;
    l.d = Eigen::MatrixXd::Zero(1, 1);
    for (int k = 0; k < d; ++k) l.states.push_back(state + "_" + std::to_string(k + 1)), l.state_groups.push_back(group);
  } else {
    const double p = 2.0 / (d * ts);  // (1 - s tau / 2) / (1 + s tau / 2) = -1 + 2 p / (s + p)
    l.a = Eigen::MatrixXd::Constant(1, 1, -p);
    l.b = Eigen::MatrixXd::Constant(1, 1, p);
    l.c = Eigen::MatrixXd::Constant(1, 1, 2.0);
    l.d = Eigen::MatrixXd::Constant(1, 1, -1.0);
    l.states = {state}, l.state_groups = {group};
  }
  return l;
}

}  // namespace

bool sensorsArePassThrough(const sensor::SensorDesign& d) {
  return !d.real && d.rate == sensor::RateKind::truth;
}

Lti sensorBlock(const sensor::SensorDesign& d, const UnitNames& n, bool discrete) {
  const std::string& s = n.suffix;
  const double ts = d.period;
  const double bts = discrete ? ts : 0.0;
  std::vector<Lti> blocks;
  std::vector<Wire> wires;
  // The three inputs enter through unit gains, so that each stage reads a block output.
  std::vector<ExternalInput> inputs;
  for (const char* in : {"gap", "rate", "accel"}) {
    blocks.push_back(gain(std::string("entry_") + in + s, std::string("true_") + in + s, 1.0, bts));
    inputs.push_back({std::string("sens_") + in + s, std::string("entry_") + in + s});
  }
  std::string gap = "true_gap" + s;  // the signal the next stage reads
  auto feed = [&](const std::string& signal, const std::string& block_input) { wires.push_back({signal, block_input}); };
  if (d.real && d.gap_filter) {
    blocks.push_back(lowPass("lp_gap_in" + s, "gap_filtered" + s, d.gap_a, "sensor_gap_filter" + s,
                             n.group + "sensor gap filter", discrete, ts));
    feed(gap, "lp_gap_in" + s);
    gap = "gap_filtered" + s;
  }
  if (d.real && d.gap_delay > 0) {
    blocks.push_back(delayLine("delay_in" + s, "gap_delayed" + s, d.gap_delay, "sensor_gap_delay" + s,
                               n.group + "sensor gap delay", discrete, ts));
    feed(gap, "delay_in" + s);
    gap = "gap_delayed" + s;
  }
  blocks.push_back(gain("out_gap_in" + s, "meas_gap" + s, 1.0, bts));
  feed(gap, "out_gap_in" + s);
  // Rate.
  if (d.rate == sensor::RateKind::truth) {
    blocks.push_back(gain("out_rate_in" + s, "meas_gap_rate" + s, 1.0, bts));
    feed("true_rate" + s, "out_rate_in" + s);
  } else if (d.rate == sensor::RateKind::difference) {
    if (discrete) {
      // raw_n = (g_n - g_{n-1}) / T_s, the state g_{n-1}.
      Lti diff;
      diff.ts = ts;
      diff.a = Eigen::MatrixXd::Zero(1, 1), diff.b = Eigen::MatrixXd::Constant(1, 1, 1.0);
      diff.c = Eigen::MatrixXd::Constant(1, 1, -1.0 / ts), diff.d = Eigen::MatrixXd::Constant(1, 1, 1.0 / ts);
      diff.inputs = {"diff_in" + s}, diff.outputs = {d.rate_filter ? "rate_raw" + s : "meas_gap_rate" + s};
      diff.states = {"sensor_previous_gap" + s}, diff.state_groups = {n.group + "sensor rate difference"};
      blocks.push_back(diff);
      feed(gap, "diff_in" + s);
      if (d.rate_filter) {
        blocks.push_back(lowPass("lp_rate_in" + s, "meas_gap_rate" + s, d.rate_a, "sensor_rate_filter" + s,
                                 n.group + "sensor rate filter", true, ts));
        wires.push_back({"rate_raw" + s, "lp_rate_in" + s});
      }
    } else if (d.rate_filter) {
      // The derivative of the measured gap through the low-pass: w s / (s + w).
      const double w = -std::log(d.rate_a) / ts;
      Lti hp;
      hp.a = Eigen::MatrixXd::Constant(1, 1, -w), hp.b = Eigen::MatrixXd::Constant(1, 1, w);
      hp.c = Eigen::MatrixXd::Constant(1, 1, -w), hp.d = Eigen::MatrixXd::Constant(1, 1, w);
      hp.inputs = {"diff_in" + s}, hp.outputs = {"meas_gap_rate" + s};
      hp.states = {"sensor_rate_filter" + s}, hp.state_groups = {n.group + "sensor rate filter"};
      blocks.push_back(hp);
      feed(gap, "diff_in" + s);
    } else {
      // An unfiltered difference has no proper continuous equivalent: the true rate stands in.
      blocks.push_back(gain("out_rate_in" + s, "meas_gap_rate" + s, 1.0, 0.0));
      feed("true_rate" + s, "out_rate_in" + s);
    }
  } else {
    // Observer on the measured gap and the (filtered) accelerometer.
    std::string acc = "true_accel" + s;
    if (d.real && d.accel_filter) {
      blocks.push_back(lowPass("lp_acc_in" + s, "accel_filtered" + s, d.accel_a, "sensor_accel_filter" + s,
                               n.group + "sensor accelerometer filter", discrete, ts));
      feed(acc, "lp_acc_in" + s);
      acc = "accel_filtered" + s;
    }
    Lti ob;
    ob.ts = bts;
    ob.inputs = {"obs_gap" + s, "obs_accel" + s}, ob.outputs = {"meas_gap_rate" + s};
    ob.states = {"sensor_observer_gap" + s, "sensor_observer_rate" + s};
    ob.state_groups = {n.group + "sensor rate observer", n.group + "sensor rate observer"};
    ob.a.resize(2, 2), ob.b.resize(2, 2), ob.c.resize(1, 2), ob.d.resize(1, 2);
    if (discrete) {
      // The state is x_{n-1}: x_n = Phi x_{n-1} + Gamma v_n is both the output and the update.
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < 2; ++c) ob.a(r, c) = d.phi[r][c], ob.b(r, c) = d.gamma[r][c];
      ob.c = ob.a.row(1);
      ob.d = ob.b.row(1);
    } else {
      ob.a << -d.l1, 1.0, -d.l2, 0.0;
      ob.b << d.l1, 0.0, d.l2, 1.0;
      ob.c << 0.0, 1.0;
      ob.d << 0.0, 0.0;
    }
    blocks.push_back(ob);
    feed(gap, "obs_gap" + s);
    feed(acc, "obs_accel" + s);
  }
  std::vector<const Lti*> ptrs;
  for (const Lti& blk : blocks) ptrs.push_back(&blk);
  Lti out = connect(ptrs, wires, inputs, {"meas_gap" + s, "meas_gap_rate" + s});
  out.check();
  return out;
}

Lti currentLoopBlock(const actuator::LoopDesign& d, const UnitNames& n, bool discrete) {
  const std::string& s = n.suffix;
  Lti l;
  l.ts = discrete ? d.period : 0.0;
  l.inputs = {"loop_cmd" + s, "loop_meas" + s};
  l.outputs = {"voltage_cmd" + s};
  const int nz = d.integral ? 1 : 0;
  l.a = Eigen::MatrixXd::Constant(nz, nz, discrete ? 1.0 : 0.0);
  l.b.resize(nz, 2), l.c.resize(1, nz), l.d.resize(1, 2);
  if (d.integral) {
    const double step = discrete ? d.period : 1.0;
    l.b << step, -step;
    l.c << d.ki;
    l.states = {"current_loop_integral" + s};
    l.state_groups = {n.group + "current loop integral"};
  }
  l.d << d.kp, -d.kp;
  l.check();
  return l;
}

Lti withPreviousHeldInputs(const Lti& p, int held, const std::vector<std::string>& accel_outputs,
                           const std::vector<std::string>& unit_groups) {
  if (!p.discrete()) throw std::logic_error("withPreviousHeldInputs: a discrete plant is needed");
  const int n = p.nx(), nu = p.nu(), ny = p.ny();
  Lti q = p;
  q.a = Eigen::MatrixXd::Zero(n + held, n + held);
  q.a.topLeftCorner(n, n) = p.a;
  q.b = Eigen::MatrixXd::Zero(n + held, nu);
  q.b.topRows(n) = p.b;
  q.b.bottomLeftCorner(held, held).setIdentity();
  q.c = Eigen::MatrixXd::Zero(ny, n + held);
  q.c.leftCols(n) = p.c;
  for (int k = 0; k < held; ++k) {
    q.states.push_back("held_prev_" + p.inputs[k]);
    q.state_groups.push_back(k < static_cast<int>(unit_groups.size()) ? unit_groups[k] + "previous held input"
                                                                     : "previous held input");
  }
  for (const std::string& o : accel_outputs) {
    const int r = p.output(o);
    // y = C x + D_held u_{n-1} + D_exo w_n.
    q.c.block(r, n, 1, held) = p.d.block(r, 0, 1, held);
    q.d.block(r, 0, 1, held).setZero();
  }
  q.check();
  return q;
}

}  // namespace maglev::analysis
