"""Radar benchmark: the OFDM front end on one slot's frame, and the frame's synthesis with 100
reflectors, beside what the measurement model (the paper's eq. (4)) costs a slot. Interleaved,
frame by frame, so that all see the same machine load. Targets (issue 26): front end median
at most 2 ms, synthesis with 100 reflectors at most 2 ms."""

from __future__ import annotations

import math
import time

import numpy as np

from bench.common import Row, print_table

FRAMES = 2000


def run() -> None:
    from isac_common import ofdm_radar
    from isac_common.model import SPEED_OF_LIGHT_MPS
    from isac_common.params import RadarParams, SystemParams
    from isac_sensing.frontend import FrontEnd

    system, radar = SystemParams(), RadarParams()
    rng = np.random.default_rng(0)
    rows = []
    for bandwidth_hz in (1e6, 20e6):
        system = SystemParams(bandwidth_hz=bandwidth_hz)
        num = ofdm_radar.numerology(system, radar)
        fe = FrontEnd(num, radar.cfar_pfa, radar.cfar_guard_cells, radar.cfar_training_cells, radar.max_detections)
        # Bob, Eve and 3 clutter echoes, as cluttered.yaml makes them, at ranges of the area.
        ranges = rng.uniform(60.0, 1400.0, size=(FRAMES, 5))
        many = rng.uniform(60.0, 1400.0, size=(FRAMES, 100))
        snr = ofdm_radar.echo_snr(system, radar, ranges, 0.0)
        samples = {name: np.empty(FRAMES) for name in ('frontend', 'synth5', 'synth100', 'measurement')}
        for i in range(FRAMES):
            symbols = ofdm_radar.transmit_symbols(radar.symbol_seed, i, num)
            phases = np.exp(2j * math.pi * rng.uniform(size=100))
            start = time.perf_counter()
            frame = ofdm_radar.synthesise(
                symbols,
                2 * ranges[i] / SPEED_OF_LIGHT_MPS,
                rng.uniform(-1000, 1000, 5),
                np.sqrt(snr[i]) * phases[:5],
                num,
                rng,
            )
            samples['synth5'][i] = time.perf_counter() - start
            start = time.perf_counter()
            ofdm_radar.synthesise(
                symbols, 2 * many[i] / SPEED_OF_LIGHT_MPS, rng.uniform(-1000, 1000, 100), 0.01 * phases, num, rng
            )
            samples['synth100'][i] = time.perf_counter() - start
            start = time.perf_counter()
            fe.process(frame, symbols)
            samples['frontend'][i] = time.perf_counter() - start
            start = time.perf_counter()
            # The measurement model's slot: each echo's range with its Gaussian error (World.observe).
            ranges[i] + 2.0 * rng.standard_normal(5)
            samples['measurement'][i] = time.perf_counter() - start
        label = f'B = {bandwidth_hz / 1e6:g} MHz, {num.subcarriers} x {num.symbols} cells'
        rows += [
            Row(f'front end: map, CFAR, refinement ({label})', samples['frontend'], 'target: median <= 2000 us'),
            Row(f'frame synthesis, 5 reflectors ({label})', samples['synth5'], 'Bob, Eve, 3 clutter'),
            Row(f'frame synthesis, 100 reflectors ({label})', samples['synth100'], 'target: median <= 2000 us'),
            Row('measurement model: 5 ranges with their error (eq. (4))', samples['measurement'], 'the oracle'),
        ]
    print_table('Radar (one slot)', rows)
