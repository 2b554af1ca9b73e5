"""Python re-implementations of the built-in controllers (control/pidsat.cc, control/robust_pi.cc),
operation for operation, so that a run with them must equal the built-in run bit for bit."""

import math


class PyPidSat:
    """PIDSAT: I = I_ff + kP e + kI int(e) + kD e', clamped, conditional integration."""

    def __init__(self, sc):
        self.kp = sc["controller.pidsat.kp"]
        self.ki = sc["controller.pidsat.ki"]
        self.kd = sc["controller.pidsat.kd"]
        self.ff = sc.feedforward_current()
        self.target = sc["sim.target_gap"]
        self.period = sc["sim.control_period"]
        self.current_max = sc["controller.current_max"]
        self.integral = 0.0
        self.calls = 0

    def reset(self):
        self.integral = 0.0
        self.calls = 0

    def update(self, m):
        self.calls += 1
        e = m.gap - self.target
        cur = self.ff + self.kp * e + self.ki * self.integral + self.kd * m.gap_rate
        clamped = False
        if cur > self.current_max:
            cur, clamped = self.current_max, True
        if cur < 0.0:
            cur, clamped = 0.0, True
        if not clamped:
            self.integral += e * self.period
        return cur


class PyRobustPi:
    """RobustPI (eqs. 9-15, sign fixed): u = (kp + dkp) s, I = sqrt(clamp(u, 0, I_max^2))."""

    def __init__(self, sc):
        g = lambda k: sc["controller.robustpi." + k]  # noqa: E731
        self.kp, self.theta, self.sigma, self.gamma = g("kp"), g("integral_ratio"), g("sigma"), g("gamma")
        self.zeta, self.varphi, self.b_hat0 = g("zeta"), g("varphi"), g("b_hat0")
        self.beta1 = sc.beta1()
        self.u_max = sc["controller.current_max"] * sc["controller.current_max"]
        self.target = sc["sim.target_gap"]
        self.period = sc["sim.control_period"]
        self.reset()

    def reset(self):
        self.integral = 0.0
        self.b_hat = self.b_hat0

    def update(self, m):
        eps1 = m.gap - self.target
        eps2 = m.gap_rate
        omega = self.beta1 * eps1 + eps2
        s = omega + self.theta * self.integral
        psi = 1.0 + self.varphi + abs(eps1) + abs(eps2)
        denom = psi * abs(s) + self.zeta
        dkp = self.b_hat * psi * psi / denom
        u = (self.kp + dkp) * s
        uc, clamped = u, False
        if uc > self.u_max:
            uc, clamped = self.u_max, True
        if uc < 0.0:
            uc, clamped = 0.0, True
        if not clamped:
            self.integral += omega * self.period
            self.b_hat += self.period * (-self.sigma * self.gamma * self.b_hat
                                         + self.sigma * psi * psi * s * s / denom)
        return math.sqrt(uc)
