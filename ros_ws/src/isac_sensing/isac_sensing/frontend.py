"""The OFDM radar front end: from one slot's received frame Y[k, m] (isac_common.ofdm_radar) to
detections with range, Doppler, measured SNR and the variances the Cramer-Rao bound gives at it.

1. Divide out the known data symbols: Z = Y / X (QPSK of unit modulus: Y conj(X)), which leaves
   each reflector's tone in k (its delay) and in m (its Doppler).
2. Window (Hann in both, from scipy.signal.windows: -31 dB sidelobes, so that a strong echo does
   not bury a weak one) and a 2-D FFT (scipy.fft): the range-Doppler map, N range cells by M
   Doppler cells, both circular.
3. CA-CFAR: each cell's power against alpha times the mean of the training ring around it (guard
   cells left out), alpha = n (P_fa^(-1/n) - 1) for n independent training cells of exponential
   noise: the design false-alarm probability, whatever the noise level. The window correlates
   neighbouring cells (Hann: 4/9 of the power of the next cell), which makes the ring's mean vary
   more than n independent cells would: n is the ring's effective number of independent cells,
   n^2 / sum of the squared correlations over its pairs (416 cells count as 117 at the defaults;
   with 416 the false alarms came out 1.5 times the design at 1e-5). The ring's sums are box
   filters (scipy.ndimage.uniform_filter, wrapping as the map does), not a loop over cells.
4. Each detection is a cell above its threshold and the largest of its 3 x 3 neighbours; the
   strongest ``max_detections`` are kept (the rest counted as cut).
5. Sub-cell range and Doppler: a parabola through the log power of the peak and its neighbours
   (the Hann main lobe is close to a Gaussian), then Newton steps on the unwindowed periodogram
   |sum_k sum_m Z e^(j 2 pi k df tau) e^(-j 2 pi f m T_s)|^2, whose peak is the maximum-likelihood
   estimate of one tone: it reaches the Cramer-Rao bound above the threshold SNR, which
   interpolation alone does not.
6. The SNR measured from the refined peak and the noise level of the training ring, and from it
   the range and Doppler variances of the bound (ofdm_radar.range_crb_m2, doppler_crb_hz2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from isac_common import model
from isac_common.model import SPEED_OF_LIGHT_MPS
from isac_common.ofdm_radar import Numerology, check_cfar_window, doppler_crb_hz2, numerology, range_crb_m2
from isac_common.params import RadarParams, SystemParams

PD_QUADRATURE_NODES = 32  # detection_probability's quadrature (24 already agree with scipy's to 1e-12)
NEWTON_STEPS = 3  # each alternates a range and a Doppler step; 3 reach the bound (tests/test_frontend.py)


@dataclass(frozen=True)
class Detection:
    range_m: float
    doppler_hz: float
    integrated_snr: float  # N M |a|^2 as measured (linear)
    range_var_m2: float  # the Cramer-Rao bound at that SNR
    doppler_var_hz2: float
    range_cell: int
    doppler_cell: int  # 0 .. M-1, circular (cells above M / 2 are negative Dopplers)


@dataclass(frozen=True)
class FrameResult:
    detections: list[Detection]
    cut: int  # detections beyond max_detections, left out (the weakest)


def cfar_factor(training_cells: float, pfa: float) -> float:
    """alpha of CA-CFAR: P(cell > alpha * mean of n exponential cells) = (1 + alpha / n)^(-n) = pfa."""
    n = training_cells
    return n * (pfa ** (-1.0 / n) - 1.0)


def power_correlation(window: np.ndarray, lags: np.ndarray) -> np.ndarray:
    """The correlation of the noise power of two map cells ``lags`` apart, for white noise under
    ``window``: |sum w^2 e^(-j 2 pi lag n / N)|^2 / (sum w^2)^2."""
    n = np.arange(len(window))
    w2 = window**2
    rho = np.abs(np.exp(-2j * np.pi * np.outer(lags, n) / len(window)) @ w2) / np.sum(w2)
    return rho**2


def effective_training_cells(window_range: np.ndarray, window_doppler: np.ndarray, inner: int, outer: int) -> float:
    """How many independent cells the training ring (an outer square without its inner one) is
    worth for the variance of its mean: n^2 / sum over its pairs of their power correlation."""
    ring = np.ones((outer, outer))
    lo = (outer - inner) // 2
    ring[lo : lo + inner, lo : lo + inner] = 0.0
    lags = np.arange(-(outer - 1), outer)
    kernel = np.outer(power_correlation(window_range, lags), power_correlation(window_doppler, lags))
    import scipy.signal  # here, not at the top: see FrontEnd

    pairs = float(np.sum(scipy.signal.fftconvolve(ring, kernel, mode='same') * ring))
    return float(np.sum(ring)) ** 2 / pairs


class FrontEnd:
    """The processing of one numerology, its windows and CFAR constants made once."""

    def __init__(self, num: Numerology, pfa: float, guard_cells: int, training_cells: int, max_detections: int) -> None:
        # scipy.signal, .fft and .ndimage are imported by the front end that uses them, not by the
        # module: importing them cost each process that imports this one (the planner, for its
        # model of the radar; sensing_node with the measurement model) about 1 s of CPU.
        import scipy.fft
        import scipy.ndimage
        import scipy.signal.windows

        self.num = num
        n, m = num.subcarriers, num.symbols
        self.window_range = scipy.signal.windows.hann(n, sym=False)
        self.window_doppler = scipy.signal.windows.hann(m, sym=False)
        self.window = np.outer(self.window_range, self.window_doppler).astype(np.float32)
        # The noise power of one map cell, per unit of noise power per frame cell: sum of w^2.
        self.noise_gain = float(np.sum(self.window_range**2) * np.sum(self.window_doppler**2))
        check_cfar_window(num, guard_cells, training_cells)
        inner = 2 * guard_cells + 1
        outer = 2 * (guard_cells + training_cells) + 1
        self.inner, self.outer = inner, outer
        self.training_count = outer * outer - inner * inner
        self.training_effective = effective_training_cells(self.window_range, self.window_doppler, inner, outer)
        self.alpha = cfar_factor(self.training_effective, pfa)
        self.max_detections = max_detections

    @property
    def window_loss(self) -> float:
        """The share of the integrated SNR the Hann windows keep at a cell-centred peak:
        (sum w)^2 / (N sum w^2) in each dimension (2/3 each)."""
        n, m = self.num.subcarriers, self.num.symbols
        return float(
            np.sum(self.window_range) ** 2
            / (n * np.sum(self.window_range**2))
            * np.sum(self.window_doppler) ** 2
            / (m * np.sum(self.window_doppler**2))
        )

    def detection_probability(self, integrated_snr):
        """The theory this detector is held to, for a non-fluctuating target on a cell's centre:
        2 P / noise is noncentral chi-square (2 degrees, noncentrality 2 s, s the peak's SNR), the
        threshold alpha times the ring's mean, which is Gamma with the ring's effective number n of
        cells; P_d is the chi-square tail averaged over that mean, by Gauss-generalised-Laguerre
        quadrature on the Gamma's density (PD_QUADRATURE_NODES nodes: scipy's adaptive quadrature to
        1e-12, tests/test_frontend.py, at a thousandth of its cost). Takes and returns an array, or a
        float for a float."""
        import scipy.special
        import scipy.stats

        n = self.training_effective
        nodes, weights = scipy.special.roots_genlaguerre(PD_QUADRATURE_NODES, n - 1.0)
        weights = weights / scipy.special.gamma(n)  # of x^(n-1) e^-x / Gamma(n); the mean is x / n
        peak = np.asarray(integrated_snr, dtype=float)[..., None] * self.window_loss
        tail = scipy.stats.ncx2.sf(2.0 * self.alpha * nodes / n, 2, 2.0 * peak)
        value = np.clip(np.sum(weights * tail, axis=-1), 0.0, 1.0)
        return float(value) if np.ndim(integrated_snr) == 0 else value

    def range_doppler_map(self, frame: np.ndarray, symbols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Z, power): the frame with the symbols divided out, and the windowed map's power,
        range cell along axis 0 (delay tau at cell tau B), Doppler cell along axis 1."""
        import scipy.fft  # (a lookup in sys.modules once the constructor has imported it)

        z = frame * np.conj(symbols)
        spectrum = scipy.fft.fft(scipy.fft.ifft(z * self.window, axis=0, norm='forward'), axis=1)
        return z, (spectrum.real**2 + spectrum.imag**2)

    def threshold(self, power: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(threshold, noise level): alpha times the training ring's mean, per cell, and the mean."""
        import scipy.ndimage

        outer_sum = scipy.ndimage.uniform_filter(power, self.outer, mode='wrap') * self.outer**2
        inner_sum = scipy.ndimage.uniform_filter(power, self.inner, mode='wrap') * self.inner**2
        noise = (outer_sum - inner_sum) / self.training_count
        return self.alpha * noise, noise

    def process(self, frame: np.ndarray, symbols: np.ndarray) -> FrameResult:
        import scipy.ndimage

        z, power = self.range_doppler_map(frame, symbols)
        threshold, noise = self.threshold(power)
        peaks = (power > threshold) & (power >= scipy.ndimage.maximum_filter(power, 3, mode='wrap'))
        cells = np.argwhere(peaks)
        order = np.argsort(-power[peaks], kind='stable')
        kept, cut = cells[order[: self.max_detections]], max(0, len(cells) - self.max_detections)
        # The refinement's products in double precision: a complex64 frame times a complex128
        # steering vector has no BLAS kernel and took 100 ms a detection.
        z128 = z.astype(np.complex128)
        detections = [self._measure(z128, power, noise, int(k), int(m)) for k, m in kept]
        return FrameResult(detections, cut)

    def _measure(self, z: np.ndarray, power: np.ndarray, noise: np.ndarray, k0: int, m0: int) -> Detection:
        num = self.num
        n, m = num.subcarriers, num.symbols
        # Fractional cells from a parabola through the log power (the Hann lobe is near Gaussian).
        dk = _parabola(power[(k0 - 1) % n, m0], power[k0, m0], power[(k0 + 1) % n, m0])
        dm = _parabola(power[k0, (m0 - 1) % m], power[k0, m0], power[k0, (m0 + 1) % m])
        theta = 2.0 * math.pi * (k0 + dk) / n  # phase step over subcarriers: 2 pi df tau
        phi = 2.0 * math.pi * (m0 + dm) / m  # phase step over symbols: 2 pi f T_s
        ks, ms = np.arange(n), np.arange(m)
        for _ in range(NEWTON_STEPS):
            theta = _newton(z @ np.exp(-1j * phi * ms), ks, theta, +1)
            phi = _newton(np.exp(1j * theta * ks) @ z, ms, phi, -1)
        peak = np.exp(1j * theta * ks) @ z @ np.exp(-1j * phi * ms)
        noise_per_cell = float(noise[k0, m0]) / self.noise_gain
        # |peak|^2 = |a N M|^2 + noise N M on average: the noise part taken off.
        snr = max(float(abs(peak) ** 2) / (noise_per_cell * n * m) - 1.0, 1e-12)
        delay_s = (theta % (2.0 * math.pi)) / (2.0 * math.pi * num.spacing_hz)
        phi = (phi + math.pi) % (2.0 * math.pi) - math.pi  # Doppler in (-1/2T_s, 1/2T_s]
        return Detection(
            range_m=SPEED_OF_LIGHT_MPS * delay_s / 2.0,
            doppler_hz=phi / (2.0 * math.pi * num.symbol_s),
            integrated_snr=snr,
            range_var_m2=float(range_crb_m2(snr, num)),
            doppler_var_hz2=float(doppler_crb_hz2(snr, num)),
            range_cell=k0,
            doppler_cell=m0,
        )


def _parabola(left: float, centre: float, right: float) -> float:
    """The vertex offset, in cells, of a parabola through three log powers (0 when flat)."""
    a, b, c = (math.log(max(v, 1e-300)) for v in (left, centre, right))
    denom = a - 2.0 * b + c
    return 0.0 if denom >= 0.0 else max(-0.5, min(0.5, 0.5 * (a - c) / denom))


def _newton(samples: np.ndarray, index: np.ndarray, angle: float, sign: int) -> float:
    """One Newton step towards the peak of |S(x)|^2, S(x) = sum_i s_i e^(sign j x i): the
    periodogram of a tone, whose maximum is its maximum-likelihood frequency."""
    phase = np.exp(sign * 1j * angle * index)
    s0 = samples @ phase
    s1 = samples @ (sign * 1j * index * phase)
    s2 = samples @ (-(index**2) * phase)
    first = 2.0 * (np.conj(s0) * s1).real
    second = 2.0 * (abs(s1) ** 2 + (np.conj(s0) * s2).real)
    if second >= 0.0:  # not at a maximum's side: keep the start
        return angle
    return angle - first / second


def front_end_for(system: SystemParams, radar: RadarParams) -> FrontEnd:
    """The front end of a scenario's system and radar parameters."""
    return FrontEnd(
        numerology(system, radar),
        radar.cfar_pfa,
        radar.cfar_guard_cells,
        radar.cfar_training_cells,
        radar.max_detections,
    )


@dataclass(frozen=True)
class Echoes:
    """A slot's detections in the echo cloud's terms (isac/echoes): what the measurement model's
    world hands sensing, here measured, with each range's variance besides."""

    delay_s: np.ndarray
    doppler_hz: np.ndarray
    snr_db: np.ndarray  # integrated, float32 as the cloud carries it
    range_var_m2: np.ndarray
    doppler_var_hz2: np.ndarray
    cut: int


def echoes_of(result: FrameResult) -> Echoes:
    d = result.detections
    return Echoes(
        delay_s=model.delay_from_range_s(np.array([x.range_m for x in d])),
        doppler_hz=np.array([x.doppler_hz for x in d]),
        snr_db=np.array([10.0 * math.log10(x.integrated_snr) for x in d], dtype=np.float32),
        range_var_m2=np.array([x.range_var_m2 for x in d]),
        doppler_var_hz2=np.array([x.doppler_var_hz2 for x in d]),
        cut=result.cut,
    )
