"""The system model's figures for given parameters: rates against horizontal distance.

``python -m isac_sensing.link_budget --out DIR`` prints a table of R_b, R_w and the secrecy rate
for Bob at distance r and Eve at a fixed distance, and plots R_b against distance. It evaluates
the Section II formulas only: no tracking, no trajectory design.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from .model import link_rates_bps, slant_range_m
from .params import ParameterError, SystemParams


def rate_table(params: SystemParams, distances_m: np.ndarray, eve_distance_m: float) -> list[dict]:
    uav_xy = np.zeros((len(distances_m), 2))
    bob_xy = np.stack([distances_m, np.zeros_like(distances_m)], axis=-1)
    eve_xy = np.broadcast_to([0.0, eve_distance_m], bob_xy.shape)
    rate_bob, rate_eve, secrecy = link_rates_bps(params, uav_xy, bob_xy, eve_xy)
    return [{'horizontal_distance_m': float(d), 'range_m': float(slant_range_m([0, 0], [d, 0], params.altitude_m)),
             'rate_bob_mbps': float(rb) / 1e6, 'rate_eve_mbps': float(re) / 1e6, 'secrecy_mbps': float(rs) / 1e6}
            for d, rb, re, rs in zip(distances_m, rate_bob, rate_eve, secrecy)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', type=pathlib.Path, default=pathlib.Path('runs/link-budget'))
    parser.add_argument('--eve-distance-m', type=float, default=200.0,
                        help="Eve's horizontal distance from the UAV (default 200 m)")
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='override a system parameter, e.g. --set tx_power_dbm=30')
    args = parser.parse_args(argv)
    try:
        overrides = {}
        for item in args.set:
            name, _, value = item.partition('=')
            overrides[name] = float(value)
        params = SystemParams.from_mapping(overrides)
    except (ParameterError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    distances = np.array([0.0, 25.0, 50.0, 100.0, 200.0, 400.0, 800.0])
    rows = rate_table(params, distances, args.eve_distance_m)
    print('System model only (Section II formulas at the paper defaults; p_0 and f_c chosen, see README).')
    print(f'Eve at {args.eve_distance_m:g} m horizontal distance from the UAV, H = {params.altitude_m:g} m.')
    print(f'{"dist [m]":>9} {"range [m]":>10} {"R_b [Mbit/s]":>13} {"R_w [Mbit/s]":>13} {"R_s+ [Mbit/s]":>14}')
    for r in rows:
        print(f'{r["horizontal_distance_m"]:9.0f} {r["range_m"]:10.1f} {r["rate_bob_mbps"]:13.3f} '
              f'{r["rate_eve_mbps"]:13.3f} {r["secrecy_mbps"]:14.3f}')
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / 'link_budget.json').write_text(json.dumps({'params': params.to_dict(), 'rows': rows}, indent=2))
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fine = np.linspace(0.0, 1000.0, 400)
    fine_rows = rate_table(params, fine, args.eve_distance_m)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(fine, [r['rate_bob_mbps'] for r in fine_rows], label="Bob's rate $R_b$")
    ax.axhline(fine_rows[0]['rate_eve_mbps'], color='C3', ls='--', label=f"Eve's rate at {args.eve_distance_m:g} m")
    ax.plot(fine, [r['secrecy_mbps'] for r in fine_rows], label='secrecy rate $[R_b - R_w]^+$')
    ax.set_xlabel("horizontal UAV-Bob distance ||q - b|| [m]")
    ax.set_ylabel('rate [Mbit/s]')
    ax.set_title('Link budget at the paper defaults')
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / 'link_budget.png', dpi=120)
    print(f'wrote {args.out / "link_budget.json"} and {args.out / "link_budget.png"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
