"""The UAV's OFDM radar: its numerology, the echo frame of the paper's eq. (1) after the receiver's
per-symbol FFT, the radar equation that sets each echo's strength, and the Cramer-Rao bounds of
range and Doppler that the front end (isac_sensing.frontend) is held to.

The UAV sends Bob's data as OFDM: N subcarriers spaced df = B / N over the bandwidth B, symbols of
T_s = 1 / df + T_cp. M symbols of a slot are processed for sensing. For reflector i at delay tau_i
with Doppler f_i the received subcarrier k of symbol m is

    Y[k, m] = sum_i a_i X[k, m] exp(-j 2 pi k df tau_i) exp(j 2 pi f_i m T_s) + W[k, m]

(eq. (1)), X the known data symbols (QPSK of unit power) and W the receiver's noise. Units: W is
CN(0, 1) per cell, so |a_i|^2 is the echo's SNR per cell (its received power over the noise power
k T0 B F in the whole band; both divide among the N subcarriers alike). Summed coherently over
the N M cells of a frame the SNR is N M |a_i|^2: the processing gain.

Assumptions, stated: the transmitter's leakage into its own receiver is cancelled (full-duplex
self-interference cancellation, as the ISAC literature and the paper assume), every round trip
fits in the cyclic prefix (checked: no inter-symbol interference), and a target moves too little
within one frame to change range cell (range migration over M T_s: checked for the defaults in the
numerology table of docs/radar.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .cdr import image_cdr, image_fields
from .model import SPEED_OF_LIGHT_MPS
from .params import ParameterError, RadarParams, SystemParams, db_to_linear, dbm_to_watt

BOLTZMANN_J_PER_K = 1.380649e-23
REFERENCE_TEMPERATURE_K = 290.0  # T0 of the noise figure's definition
BYTES_PER_CELL = 8  # a complex64 sample
# The frame on its topic: a sensor_msgs/Image of N rows (subcarriers) by M columns (symbols), each
# cell two float32 (real, imaginary): a standard message and encoding that the recorder, rosbags
# and Foxglove read without a package of ours, its layout checked by its own fields.
FRAME_ENCODING = '32FC2'
# The most cells a frame may have (2 MB): the numerology is refused beyond it, and so is a frame
# from outside, before anything is allocated for it.
MAX_FRAME_CELLS = 262_144


@dataclass(frozen=True)
class Numerology:
    """What the waveform resolves and where it becomes ambiguous."""

    subcarriers: int  # N
    symbols: int  # M
    bandwidth_hz: float  # B
    carrier_hz: float  # f_c
    cyclic_prefix_s: float

    @property
    def spacing_hz(self) -> float:
        """df = B / N."""
        return self.bandwidth_hz / self.subcarriers

    @property
    def symbol_s(self) -> float:
        """T_s = 1 / df + T_cp: one OFDM symbol with its cyclic prefix."""
        return 1.0 / self.spacing_hz + self.cyclic_prefix_s

    @property
    def range_bin_m(self) -> float:
        """c / (2 B): one range cell (the range resolution)."""
        return SPEED_OF_LIGHT_MPS / (2.0 * self.bandwidth_hz)

    @property
    def max_range_m(self) -> float:
        """c / (2 df) = N range cells: beyond it a range folds back (unambiguous range)."""
        return SPEED_OF_LIGHT_MPS / (2.0 * self.spacing_hz)

    @property
    def doppler_bin_hz(self) -> float:
        """1 / (M T_s): one Doppler cell (the Doppler resolution)."""
        return 1.0 / (self.symbols * self.symbol_s)

    @property
    def max_doppler_hz(self) -> float:
        """1 / (2 T_s): Dopplers within +- this are unambiguous."""
        return 1.0 / (2.0 * self.symbol_s)

    @property
    def speed_bin_mps(self) -> float:
        """The Doppler cell as a range rate: c / (2 f_c M T_s)."""
        return SPEED_OF_LIGHT_MPS * self.doppler_bin_hz / (2.0 * self.carrier_hz)

    @property
    def max_speed_mps(self) -> float:
        return SPEED_OF_LIGHT_MPS * self.max_doppler_hz / (2.0 * self.carrier_hz)

    @property
    def processing_gain(self) -> int:
        """N M: the coherent gain of a frame over one cell."""
        return self.subcarriers * self.symbols

    @property
    def frame_bytes(self) -> int:
        """One frame as complex64 samples."""
        return self.processing_gain * BYTES_PER_CELL

    @property
    def frame_s(self) -> float:
        """M T_s: the coherent processing interval."""
        return self.symbols * self.symbol_s

    def table(self) -> list[tuple[str, float, str]]:
        """(what, value, unit), for docs/radar.md and the study."""
        return [
            ('subcarriers N', self.subcarriers, ''),
            ('symbols M', self.symbols, ''),
            ('subcarrier spacing df', self.spacing_hz, 'Hz'),
            ('symbol with cyclic prefix T_s', self.symbol_s, 's'),
            ('coherent processing interval M T_s', self.frame_s, 's'),
            ('range resolution c / 2B', self.range_bin_m, 'm'),
            ('unambiguous range c / 2df', self.max_range_m, 'm'),
            ('Doppler resolution 1 / M T_s', self.doppler_bin_hz, 'Hz'),
            ('unambiguous Doppler +- 1 / 2T_s', self.max_doppler_hz, 'Hz'),
            ('range-rate resolution', self.speed_bin_mps, 'm/s'),
            ('unambiguous range rate +-', self.max_speed_mps, 'm/s'),
            ('processing gain N M', 10.0 * math.log10(self.processing_gain), 'dB'),
            ('frame size', self.frame_bytes, 'bytes'),
        ]


def numerology(system: SystemParams, radar: RadarParams) -> Numerology:
    return Numerology(radar.subcarriers, radar.symbols, system.bandwidth_hz, system.carrier_hz, radar.cyclic_prefix_s)


def check_numerology(num: Numerology, max_range_m: float, max_range_rate_mps: float) -> None:
    """Refuses, naming the values, a numerology under which an echo of the area is ambiguous in
    range or Doppler or overruns the cyclic prefix."""
    longest_delay_s = 2.0 * max_range_m / SPEED_OF_LIGHT_MPS
    if num.max_range_m < max_range_m:
        raise ParameterError(
            f'radar.subcarriers = {num.subcarriers}: the unambiguous range c / (2 B / N) = {num.max_range_m:.0f} m '
            f"is shorter than the area's largest range {max_range_m:.0f} m; use more subcarriers"
        )
    if num.cyclic_prefix_s < longest_delay_s:
        raise ParameterError(
            f'radar.cyclic_prefix_s = {num.cyclic_prefix_s:g}: shorter than the longest round trip of the area, '
            f'{longest_delay_s:.3g} s ({max_range_m:.0f} m): its echo would spill into the next symbol'
        )
    if num.processing_gain > MAX_FRAME_CELLS:
        raise ParameterError(
            f'radar.subcarriers = {num.subcarriers}, radar.symbols = {num.symbols}: {num.processing_gain} cells a '
            f'frame, more than the {MAX_FRAME_CELLS} a frame may have'
        )
    largest_doppler_hz = 2.0 * max_range_rate_mps * num.carrier_hz / SPEED_OF_LIGHT_MPS
    if largest_doppler_hz >= num.max_doppler_hz:
        raise ParameterError(
            f'radar.subcarriers = {num.subcarriers}, radar.cyclic_prefix_s = {num.cyclic_prefix_s:g}: the '
            f'unambiguous Doppler +-{num.max_doppler_hz:.0f} Hz does not hold the largest, {largest_doppler_hz:.0f} Hz '
            f'({max_range_rate_mps:g} m/s); use fewer subcarriers'
        )


_QPSK = (np.array([1 + 1j, 1 - 1j, -1 + 1j, -1 - 1j]) / math.sqrt(2.0)).astype(np.complex64)


def check_cfar_window(num: Numerology, guard_cells: int, training_cells: int) -> None:
    """Refuses, naming the values, a CFAR window (guard and training cells on each side of the
    cell under test) wider than the range-Doppler map it slides over."""
    outer = 2 * (guard_cells + training_cells) + 1
    if outer > min(num.subcarriers, num.symbols):
        raise ParameterError(
            f'radar.cfar_guard_cells = {guard_cells}, radar.cfar_training_cells = {training_cells}: '
            f'the CFAR window of {outer} cells is wider than the map ({num.subcarriers} x {num.symbols})'
        )


def transmit_symbols(seed: int, slot: int, num: Numerology) -> np.ndarray:
    """The QPSK data symbols X[k, m] of a slot's sensing frame, of unit power: drawn from the
    shared seed and the slot, so that the radar receiver knows what the transmitter sent. (One
    draw of 0-3 a cell, looked up: two bits drawn and combined took 0.6 ms a frame.)"""
    rng = np.random.default_rng([seed, slot])
    return _QPSK[rng.integers(0, 4, size=(num.subcarriers, num.symbols), dtype=np.uint8)]


def noise_power_w(bandwidth_hz: float, noise_figure_db: float) -> float:
    """k T0 B F: the receiver's noise over the band."""
    return BOLTZMANN_J_PER_K * REFERENCE_TEMPERATURE_K * bandwidth_hz * float(db_to_linear(noise_figure_db))


def echo_snr(system: SystemParams, radar: RadarParams, range_m: Any, rcs_dbsm: Any) -> np.ndarray:
    """Each echo's SNR per cell from the monostatic radar equation:
    p_0 G^2 lambda^2 sigma / ((4 pi)^3 R^4) over k T0 B F."""
    wavelength_m = SPEED_OF_LIGHT_MPS / system.carrier_hz
    gain = db_to_linear(2.0 * radar.antenna_gain_dbi)  # transmit and receive
    received_w = (
        dbm_to_watt(system.tx_power_dbm)
        * gain
        * wavelength_m**2
        * db_to_linear(np.asarray(rcs_dbsm, dtype=float))
        / ((4.0 * math.pi) ** 3 * np.asarray(range_m, dtype=float) ** 4)
    )
    return received_w / noise_power_w(system.bandwidth_hz, radar.noise_figure_db)


def synthesise(
    symbols: np.ndarray,
    delays_s: np.ndarray,
    dopplers_hz: np.ndarray,
    amplitudes: np.ndarray,
    num: Numerology,
    rng: np.random.Generator | None,
) -> np.ndarray:
    """Y[k, m] of eq. (1) for every reflector at once: the sum over reflectors is one matrix
    product of an N x I range steering matrix and an I x M Doppler one (each an outer product of
    the subcarrier or symbol index with the reflectors' delays or Dopplers), not a loop over cells.
    ``amplitudes`` are the complex a_i (|a_i|^2 the SNR per cell); the noise is CN(0, 1) drawn
    from ``rng`` (None: the noiseless frame)."""
    k = np.arange(num.subcarriers)
    m = np.arange(num.symbols)
    steer_range = _phasor(-num.spacing_hz * np.outer(k, np.asarray(delays_s, dtype=float)))  # N x I
    steer_doppler = np.asarray(amplitudes, dtype=np.complex64)[:, None] * _phasor(
        num.symbol_s * np.outer(np.asarray(dopplers_hz, dtype=float), m)
    )  # I x M
    frame = symbols * (steer_range @ steer_doppler)
    if rng is not None:
        noise = rng.standard_normal((2, num.subcarriers, num.symbols), dtype=np.float32)
        frame += (noise[0] + 1j * noise[1]) * np.float32(math.sqrt(0.5))
    return frame.astype(np.complex64, copy=False)


def one_target_frame(
    symbols: np.ndarray,
    range_m: float,
    doppler_hz: float,
    integrated_snr: float,
    num: Numerology,
    rng: np.random.Generator | None,
    phase_rad: float | None = None,
) -> np.ndarray:
    """The frame of one reflector whose echo has the integrated SNR N M |a|^2 ``integrated_snr``:
    the case the front end's theory is stated for (its studies and tests). Its phase is drawn
    uniform from ``rng`` (before the noise) unless ``phase_rad`` is given."""
    if phase_rad is None:
        phase_rad = 2.0 * math.pi * rng.uniform() if rng is not None else 0.0
    amplitude = math.sqrt(integrated_snr / num.processing_gain) * np.exp(1j * phase_rad)
    return synthesise(
        symbols, np.array([2.0 * range_m / SPEED_OF_LIGHT_MPS]), np.array([doppler_hz]), np.array([amplitude]), num, rng
    )


def _phasor(cycles: np.ndarray) -> np.ndarray:
    """exp(j 2 pi cycles) as complex64: the phase reduced to one turn in double precision, then
    cos and sin in single (a complex exp costs five times as much, and complex64 is what a frame
    holds: its error, under 1e-6 of the amplitude, is 60 dB under the noise of a 40 dB echo)."""
    phase = (2.0 * math.pi * (cycles % 1.0)).astype(np.float32)
    out = np.empty(phase.shape, dtype=np.complex64)
    out.real = np.cos(phase)
    out.imag = np.sin(phase)
    return out


def range_crb_m2(integrated_snr: Any, num: Numerology) -> np.ndarray:
    """The Cramer-Rao bound on the variance of one target's range from a frame, at its integrated
    SNR N M |a|^2: the delay is the frequency of a complex tone over the N subcarriers (M symbols
    summed), var(2 pi df tau) >= 6 / (SNR (N^2 - 1)), and range is c tau / 2."""
    n = num.subcarriers
    delay_var_s2 = 6.0 / ((2.0 * math.pi * num.spacing_hz) ** 2 * np.asarray(integrated_snr, dtype=float) * (n * n - 1))
    return (SPEED_OF_LIGHT_MPS / 2.0) ** 2 * delay_var_s2


def doppler_crb_hz2(integrated_snr: Any, num: Numerology) -> np.ndarray:
    """The same bound on the Doppler: a tone over the M symbols, var(2 pi f T_s) >= 6 / (SNR (M^2 - 1))."""
    m = num.symbols
    return 6.0 / ((2.0 * math.pi * num.symbol_s) ** 2 * np.asarray(integrated_snr, dtype=float) * (m * m - 1))


def frame_message(frame: np.ndarray, stamp_ns: int, frame_id: str) -> bytes:
    """A slot's frame as the serialized sensor_msgs/Image of its topic."""
    rows, columns = frame.shape
    pixels = np.ascontiguousarray(frame, dtype='<c8').tobytes()
    return image_cdr(stamp_ns, frame_id, rows, columns, FRAME_ENCODING, columns * BYTES_PER_CELL, pixels)


@dataclass(frozen=True)
class FrameRead:
    """What a serialized frame message gave: its stamp (None when the bytes are no Image at all),
    and its N x M frame or why it is refused: 'malformed' (no Image), 'wrong_layout' (not this
    numerology's N x M cells of 32FC2, or its byte count not its rows times its step) or
    'not_finite' (a NaN or infinite sample)."""

    stamp: tuple[int, int] | None  # (sec, nanosec) of its header
    frame: np.ndarray | None
    refused: str = ''


def frame_from_message(data: bytes, num: Numerology) -> FrameRead:
    """A serialized frame message read, or refused with its stamp kept where it has one (so that
    its slot can go on as "no detection"). Its layout is checked before its pixels are copied; no
    frame larger than this numerology's is ever allocated."""
    fields = image_fields(data)
    if fields is None:
        return FrameRead(None, None, 'malformed')
    stamp = (fields.sec, fields.nanosec)
    expected_step = num.symbols * BYTES_PER_CELL
    if (
        fields.encoding != FRAME_ENCODING
        or fields.height != num.subcarriers
        or fields.width != num.symbols
        or fields.step != expected_step
        or fields.data_length != fields.height * fields.step  # (image_fields: all of it in the bytes)
    ):
        return FrameRead(stamp, None, 'wrong_layout')
    dtype = '>c8' if fields.is_bigendian else '<c8'
    frame = np.frombuffer(data, dtype=dtype, count=num.processing_gain, offset=fields.data_offset)
    frame = frame.reshape(num.subcarriers, num.symbols).astype(np.complex64)
    if not np.all(np.isfinite(frame)):
        return FrameRead(stamp, None, 'not_finite')
    return FrameRead(stamp, frame)
