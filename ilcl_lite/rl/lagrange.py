"""Lagrange multiplier updates for the constraint ``E[C'(xi)] <= d`` (paper Eq. 12).

Both updates are called once per batch of finished trajectories with the measured constraint
value ``J_C`` (the mean ``C'(xi)`` of the policy's latest trajectories, see ``costs``) and keep
``lambda >= 0``.

- ``GradientLagrange`` -- projected gradient ascent on the dual: ``lambda <- max(0, lambda + lr
  (J_C - d))``.  The step is proportional to the violation.  This is the fix for what users of
  OmniSafe / safety-starter-agents report (lambda that only rises, only falls or oscillates):
  there the multiplier is a parameter moved by Adam at every gradient step with a critic-side
  estimate, and Adam's normalised step is about ``lr`` whatever the size or even the persistence
  of the violation, so lambda ramps linearly and overshoots.  Here the step is plain (no
  momentum, no normalisation), measured from real trajectories, once per rollout batch.
- ``PIDLagrange`` -- the PID Lagrangian of Stooke, Achiam & Abbeel (ICML 2020, Alg. 2):
  ``I <- max(0, I + Ki e)``, ``lambda = max(0, Kp e + I + Kd max(0, J_C - J_C_prev))`` with
  ``e = J_C - d`` and EMA-smoothed ``J_C`` for the P and D terms.  The proportional term reacts
  to a violation at once and releases as soon as it stops, which damps the oscillation of the
  integral-only update.
"""

from __future__ import annotations

import math

__all__ = ["GradientLagrange", "PIDLagrange", "make_lagrange"]


def _check(name, value, positive=False):
    value = float(value)
    if not math.isfinite(value) or value < 0 or (positive and value == 0):
        raise ValueError(f"{name} must be {'positive' if positive else 'non-negative'} and "
                         f"finite, got {value}")
    return value


class GradientLagrange:
    """Projected dual gradient ascent: ``lambda <- max(0, lambda + lr (J_C - d))``."""

    def __init__(self, d: float, lr: float = 0.5, init: float = 0.0):
        self.d = _check("d", d)
        self.lr = _check("lr", lr, positive=True)
        self.value = _check("init", init)

    def update(self, jc: float) -> float:
        """One dual step with the measured constraint value ``jc``; returns the new lambda."""
        jc = float(jc)
        if not math.isfinite(jc):
            raise ValueError(f"constraint value must be finite, got {jc}")
        self.value = max(0.0, self.value + self.lr * (jc - self.d))
        return self.value

    def state_dict(self) -> dict:
        return {"value": self.value}


class PIDLagrange:
    """PID Lagrangian multiplier (Stooke et al. 2020)."""

    def __init__(self, d: float, kp: float = 1.0, ki: float = 0.1, kd: float = 0.0,
                 init: float = 0.0, ema: float = 0.5):
        self.d = _check("d", d)
        self.kp, self.ki, self.kd = _check("kp", kp), _check("ki", ki), _check("kd", kd)
        if not 0.0 <= ema < 1.0:
            raise ValueError(f"ema must be in [0, 1), got {ema}")
        self.ema = float(ema)
        self.integral = _check("init", init)      # lambda starts at init (the I term)
        self.value = self.integral
        self._jc_smooth: float | None = None
        self._jc_prev: float | None = None

    def update(self, jc: float) -> float:
        jc = float(jc)
        if not math.isfinite(jc):
            raise ValueError(f"constraint value must be finite, got {jc}")
        e = jc - self.d
        self.integral = max(0.0, self.integral + self.ki * e)
        s = jc if self._jc_smooth is None else self.ema * self._jc_smooth + (1 - self.ema) * jc
        self._jc_smooth = s
        deriv = 0.0 if self._jc_prev is None else max(0.0, s - self._jc_prev)
        self._jc_prev = s
        self.value = max(0.0, self.kp * (s - self.d) + self.integral + self.kd * deriv)
        return self.value

    def state_dict(self) -> dict:
        return {"value": self.value, "integral": self.integral}


def make_lagrange(kind: str, d: float, **kw):
    """``"gradient"`` -> GradientLagrange, ``"pid"`` -> PIDLagrange."""
    if kind == "gradient":
        return GradientLagrange(d, lr=kw.get("lr", 0.5), init=kw.get("init", 0.0))
    if kind == "pid":
        return PIDLagrange(d, kp=kw.get("kp", 1.0), ki=kw.get("ki", 0.1), kd=kw.get("kd", 0.0),
                           init=kw.get("init", 0.0))
    raise ValueError(f"unknown multiplier update {kind!r}; use 'gradient' or 'pid'")
