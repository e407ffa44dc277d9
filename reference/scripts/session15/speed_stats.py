"""Session 15's split of a per-control-step speed series (docs/fidelity.md), one definition for
the session's scripts: the slow part is a centred 1 s (100-step) moving average, the noise is
the series around it; both drop the first and last second, where the average is cut off."""
import numpy as np

K = 100  # control steps in 1 s


def _average(v):
    return np.convolve(v, np.ones(K) / K, mode="same")


def noise(v):
    """The per-step speed around its moving average (edges dropped)."""
    v = np.asarray(v, dtype=float)
    return (v - _average(v))[K:-K]


def slow_error(v, vt):
    """Mean |moving average - target| (edges dropped)."""
    v, vt = np.asarray(v, dtype=float), np.asarray(vt, dtype=float)
    return float(np.mean(np.abs(_average(v) - vt)[K:-K]))


def peak_hz(h, dt=0.01):
    """The frequency of the noise spectrum's largest peak."""
    spec = np.abs(np.fft.rfft(h))
    return float(np.fft.rfftfreq(len(h), dt)[spec.argmax()])
