"""isac-reproduce at --quick scale (fixed seeds): its outputs, and the paper's claims on them."""

from __future__ import annotations

import math
import json
import os
import subprocess

import matplotlib.pyplot as plt  # the Agg backend: tests/conftest.py
import numpy as np
import pytest

from conftest import INSTALL
from isac_experiments.batch import Job, run_batch
from isac_sim.loop import run_closed_loop
from isac_sim.world import default_scenario_path, load_scenario

pytestmark = pytest.mark.process

EXE = INSTALL / 'isac_experiments' / 'lib' / 'isac_experiments' / 'isac-reproduce'


@pytest.fixture(scope='module')
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp('figures')
    result = subprocess.run(
        [str(EXE), '--out', str(out), '--quick', '--workers', '2'],
        capture_output=True,
        text=True,
        timeout=600,
        env=os.environ,
    )
    assert result.returncode == 0, result.stderr
    assert '42/42 runs' in result.stderr  # the progress bar got to the end
    return out, json.loads((out / 'results.json').read_text())


def claim(results, number):
    return next(c for c in results['claims'] if c['claim'].startswith(f'{number}.'))


def test_every_figure_has_its_png_and_csv(quick):
    out, _ = quick
    for name in (
        'fig2a_rate_bob_cdf.png',
        'fig2b_secrecy_cdf.png',
        'fig3_noise_ratio_cdf.png',
        'fig4_rmse.png',
        'fig5_trajectories.png',
    ):
        assert (out / name).stat().st_size > 10_000, name
        image = plt.imread(out / name)  # decodes as a PNG, and is no blank canvas
        assert image.ndim == 3 and min(image.shape[:2]) >= 300, (name, image.shape)
        assert len(np.unique(image.reshape(-1, image.shape[2]), axis=0)) > 50, name  # curves, text, colours
    for name in (
        'fig2_rates_by_alpha.csv',
        'fig3_secrecy_by_noise_ratio.csv',
        'fig4_rmse.csv',
        'fig5_trajectories.csv',
        'results.md',
    ):
        assert (out / name).stat().st_size > 100, name
    rows = (out / 'fig2_rates_by_alpha.csv').read_text().splitlines()
    assert rows[0] == 'alpha,run,slot,rate_bob_mbps,rate_eve_mbps,secrecy_mbps'
    assert len(rows) == 1 + 5 * 3 * 100  # 5 alphas, 3 runs of 100 slots
    rows = (out / 'fig3_secrecy_by_noise_ratio.csv').read_text().splitlines()
    assert len(rows) == 1 + 5 * 3 * 100 and rows[1].startswith('1.0,0,0,')
    assert len((out / 'fig4_rmse.csv').read_text().splitlines()) == 1 + 100


def test_claim_1_bob_rate_rises_with_alpha(quick):
    _, results = quick
    a = results['per_alpha']
    assert a['0']['median_rate_bob_mbps'] < a['0.5']['median_rate_bob_mbps'] < a['1']['median_rate_bob_mbps']
    assert claim(results, 1)['holds']


def test_claim_2_alpha_0_leaks_least_and_alpha_1_serves_bob_best(quick):
    _, results = quick
    a = results['per_alpha']
    assert min(a, key=lambda k: a[k]['median_rate_eve_mbps']) == '0'
    assert max(a, key=lambda k: a[k]['median_rate_bob_mbps']) == '1'
    assert claim(results, 2)['holds']


def test_claim_3_alpha_half_beats_both_ends_on_mean_secrecy(quick):
    _, results = quick
    a = results['per_alpha']
    assert a['0.5']['mean_secrecy_mbps'] > max(a['0']['mean_secrecy_mbps'], a['1']['mean_secrecy_mbps'])
    assert claim(results, 3)['holds']


def test_claim_4_secrecy_falls_with_noise_ratio_and_vanishes_at_a_high_one(quick):
    _, results = quick
    r = results['per_noise_ratio']
    means = [r[k]['mean_secrecy_mbps'] for k in ('1', '2', '3', '5', '10')]
    assert all(x > y for x, y in zip(means, means[1:]))
    assert r['1']['fraction_positive_secrecy'] > 0.5
    # The first searched ratio with zero secrecy all run: zero there, positive at every smaller one.
    first = results['zero_secrecy_ratio']
    largest = claim(results, 4)['measured']['largest secrecy [bit/s] by searched ratio']
    assert first is not None and largest[f'{first:g}'] == 0.0, largest
    assert all(v > 0.0 for k, v in largest.items() if float(k) < first), largest
    assert claim(results, 4)['holds']


def test_claim_5_rmse_bounded_and_lowest_after_feedback(quick):
    _, results = quick
    rmse = np.array(results['rmse_per_slot_m'])
    assert np.all(np.isfinite(rmse)) and rmse.max() < 20.0
    measured = claim(results, 5)['measured']
    folded = measured['RMSE by slot in period, all periods pooled [m]']
    assert int(np.argmin(folded)) == 0
    assert claim(results, 5)['holds']


def test_claim_6_alpha_controls_distance_to_eve_and_bob(quick):
    _, results = quick
    a = results['per_alpha']
    assert a['0.2']['mean_uav_eve_distance_m'] > a['1']['mean_uav_eve_distance_m']
    assert a['1']['median_uav_bob_distance_m'] < 50.0
    assert claim(results, 6)['holds']


def test_batch_workers_give_the_same_runs_as_the_plain_loop():
    path = str(default_scenario_path())
    jobs = [Job(('a', k), path, {'run.slots': 40, 'run.seed': 5 + k, 'planner.alpha': 0.3}) for k in range(2)]
    results, _ = run_batch(jobs, workers=2, progress=False)
    for k in range(2):
        direct = run_closed_loop(load_scenario(path, {'run.slots': 40, 'run.seed': 5 + k, 'planner.alpha': 0.3}))
        np.testing.assert_array_equal(results[('a', k)]['waypoint_xy'], direct.waypoint_xy)
        np.testing.assert_array_equal(results[('a', k)]['secrecy_bps'], direct.secrecy_bps)


@pytest.mark.parametrize(
    'args, text',
    [
        (['--runs', '0'], '--runs = 0'),
        (['--slots', '-5'], '--slots = -5'),
        (['--scenario', '/nonexistent.yaml'], 'does not exist'),
        (['--set', 'planner.alpha=0.3'], '--set planner.alpha: isac-reproduce sets it'),
        (['--set', 'planner.alhpa=0.3'], 'unknown parameter(s) alhpa'),
        (['--set', 'alpha'], "--set 'alpha': expected SECTION.NAME=VALUE"),
        (['--workers', '2', '--scheduler', 'localhost'], "scheduler = 'localhost'"),
        (
            ['--planner-study', '--set', 'planner.horizon_slots=5'],
            '--set planner.horizon_slots: isac-reproduce sets it per setting of the study',
        ),
        (['--planner-study', '--scenario', '/tmp/x.yaml'], '--scenario does not apply'),
        (
            ['--doppler-study', '--set', 'tracker.measurement=range'],
            '--set tracker.measurement: isac-reproduce sets it per setting of the study',
        ),
        (['--doppler-study', '--planner-study'], 'not allowed with argument'),
        (
            ['--eve-study', '--set', 'eve.source=tracked'],
            '--set eve.source: isac-reproduce sets it per setting of the study',
        ),
        (
            ['--association-study', '--set', 'run.clutter_echoes=3'],
            '--set run.clutter_echoes: isac-reproduce sets it per setting of the study',
        ),
        (
            ['--sensing-study', '--set', 'radar.model=waveform'],
            '--set radar.model: isac-reproduce sets it per setting of the study',
        ),
        (
            ['--sensing-planner-study', '--set', 'planner.sensing=bob'],
            '--set planner.sensing: isac-reproduce sets it per setting of the study',
        ),
    ],
)
@pytest.mark.unit
def test_bad_arguments_are_refused(tmp_path, args, text, capsys):
    # In this process (each case through the entry point cost 4-8 s of imports): main's own refusals
    # return 2, argparse's exit with it; the installed entry point's exit status is the test below.
    from isac_experiments import reproduce

    try:
        code = reproduce.main(['--out', str(tmp_path)] + args)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and text in err, err
    assert not (tmp_path / 'runs').exists()  # refused before any run


def test_the_installed_entry_point_exits_2_naming_a_bad_argument(tmp_path):
    for args, text in ((['--runs', '0'], '--runs = 0'), (['--doppler-study', '--planner-study'], 'not allowed with')):
        result = subprocess.run([str(EXE), '--out', str(tmp_path)] + args, capture_output=True, text=True, timeout=60)
        assert result.returncode == 2 and text in result.stderr, result.stderr


@pytest.mark.unit
def test_a_stopped_batch_keeps_its_finished_runs_and_resumes(tmp_path):
    path = str(default_scenario_path())
    jobs = [Job(('a', k), path, {'run.slots': 20, 'run.seed': k}) for k in range(3)]
    first, times = run_batch(jobs[:2], workers=1, progress=False, cache_dir=tmp_path)  # "stopped" after two
    assert len(times) == 2 and len(list(tmp_path.glob('*.npz'))) == 2
    resumed, times = run_batch(jobs, workers=1, progress=False, cache_dir=tmp_path)
    assert len(times) == 1  # only the third run was computed again
    for k in range(2):
        np.testing.assert_array_equal(resumed[('a', k)]['waypoint_xy'], first[('a', k)]['waypoint_xy'])
    changed = [Job(('a', 0), path, {'run.slots': 20, 'run.seed': 99})]
    _, times = run_batch(changed, workers=1, progress=False, cache_dir=tmp_path)
    assert len(times) == 1  # a different run under the same key is not mistaken for a saved one


@pytest.mark.parametrize('damage', ['emptied', 'half', 'not a zip', 'a pickled object'])
@pytest.mark.unit
def test_a_saved_run_that_does_not_load_is_computed_again(tmp_path, damage, capsys):
    path = str(default_scenario_path())
    jobs = [Job(('a', k), path, {'run.slots': 20, 'run.seed': k}) for k in range(2)]
    first, _ = run_batch(jobs, workers=1, progress=False, cache_dir=tmp_path)
    saved = sorted(tmp_path.glob('*.npz'), key=lambda p: p.stat().st_mtime)[0]
    whole = saved.read_bytes()
    if damage == 'emptied':
        saved.write_bytes(b'')
    elif damage == 'half':
        saved.write_bytes(whole[: len(whole) // 2])
    elif damage == 'not a zip':
        saved.write_bytes(b'\x93NUMPY garbage' * 10)
    else:  # an object array: loading it would unpickle, i.e. run what the file names
        np.savez(saved, waypoint_xy=np.array([{'x': 1}], dtype=object))
    resumed, times = run_batch(jobs, workers=1, progress=False, cache_dir=tmp_path)
    assert len(times) == 1, times  # the damaged one computed again, the other loaded
    err = capsys.readouterr().err
    assert f'{saved} does not load' in err and '1 saved runs did not load' in err, err
    for k in range(2):
        np.testing.assert_array_equal(resumed[('a', k)]['waypoint_xy'], first[('a', k)]['waypoint_xy'])
    _, times = run_batch(jobs, workers=1, progress=False, cache_dir=tmp_path)
    assert times == []  # and saved whole again


def test_interrupted_reproduce_resumes_without_redoing_finished_runs(tmp_path):
    import signal

    proc = subprocess.Popen(
        [str(EXE), '--out', str(tmp_path), '--quick', '--workers', '1'],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ,
    )
    for line in proc.stderr:
        if '/42 runs' in line and int(line.split('] ')[1].split('/')[0]) >= 4:
            break
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    assert proc.returncode == 130
    # A run being written goes to NAME.partial.npz first (renamed when whole): not saved yet.
    saved = len([p for p in (tmp_path / 'runs').glob('*.npz') if not p.name.endswith('.partial.npz')])
    assert saved >= 4
    result = subprocess.run(
        [str(EXE), '--out', str(tmp_path), '--quick', '--workers', '2'],
        capture_output=True,
        text=True,
        timeout=600,
        env=os.environ,
    )
    assert result.returncode == 0, result.stderr
    assert f'{saved} of 42 runs loaded' in result.stderr
    assert json.loads((tmp_path / 'results.json').read_text())['meta']['runs_computed'] == 42 - saved


def test_set_reaches_every_run_and_the_global_check_reports_its_largest_gap(tmp_path):
    result = subprocess.run(
        [
            str(EXE),
            '--out',
            str(tmp_path),
            '--quick',
            '--runs',
            '1',
            '--slots',
            '30',
            '--workers',
            '1',
            '--set',
            'planner.certificate_max_boxes=2000',
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr
    results = json.loads((tmp_path / 'results.json').read_text())
    gap = results['largest_optimality_gap_bps']
    assert gap is not None and 0.0 <= gap < 1e6
    assert f'global bound on (17), over every slot: {gap:.0f} bit/s' in (tmp_path / 'results.md').read_text()


def test_a_filter_assuming_half_or_twice_the_true_noise_is_over_or_under_confident(quick):
    out, results = quick
    mismatch = results['filter_noise_mismatch']
    assert list(mismatch) == ['0.5', '1', '2']
    nees = [mismatch[f]['mean_nees'] for f in mismatch]
    # Assuming less noise than there is shrinks P: the errors look larger against it, and the
    # other way round. (The matched filter's mean is above 4 at this scale: Bob's turn at slot
    # 75 is no part of the model; its median is near 4.)
    assert nees[0] > nees[1] > nees[2] > 0
    assert 2.0 < mismatch['1']['median_nees'] < 6.0
    assert all(0 < mismatch[f]['tracking_rmse_m'] < 20 for f in mismatch)
    text = (out / 'results.md').read_text()
    assert '## The filter against the truth (alpha = 0.5)' in text and '| 0.5 |' in text


def run_study(tmp_path, flag: str, runs: int, slots: int, workers: int, name: str, figure: str) -> tuple[dict, str]:
    """isac-reproduce FLAG at a small scale: its NAME_study.json and the table's text (and the figure)."""
    result = subprocess.run(
        [str(EXE), '--out', str(tmp_path), flag, '--runs', str(runs), '--slots', str(slots), '--workers', str(workers)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr
    assert (tmp_path / figure).stat().st_size > 10_000
    return json.loads((tmp_path / f'{name}_study.json').read_text()), (tmp_path / f'{name}_study.md').read_text()


def test_the_planner_study_compares_every_mode_with_the_papers_planner_on_the_same_seeds(tmp_path):
    from isac_experiments import planner_study
    from isac_sim.world import load_scenario

    runs, slots = 2, 40
    study, table = run_study(tmp_path, '--planner-study', runs, slots, 2, 'planner', 'fig7_planners.png')
    assert set(study['horizon']) == set(planner_study.HORIZON_SCENARIOS)
    for scenario, by_h in study['horizon'].items():
        assert list(by_h) == [str(h) for h in planner_study.HORIZONS]
        assert by_h['1']['secrecy_gain_bps']['mean'] == 0.0  # the reference against itself
        for h, v in by_h.items():
            assert f'| {scenario} | {h} |' in table
            assert 0.0 < v['solve_time_s']['median'] <= v['solve_time_s']['p99'] <= v['solve_time_s']['max']
    assert set(study['objective']) == {'mean', 'expected'}
    assert set(study['eve_error']) == {'0', '10', '30'} and set(study['eve_error']['30']) == set(
        planner_study.EVE_MODELS
    )
    # The reference runs are the plain loop's runs of the paper's planner on those seeds.
    for k in range(runs):
        loop = run_closed_loop(
            load_scenario(planner_study.scenario_file('paper_default'), {'run.seed': 1 + k, 'run.slots': slots})
        )
        for reference in (study['horizon']['paper_default']['1'], study['objective']['mean']):
            assert reference['secrecy_bps']['per_run'][k] == float(np.mean(loop.secrecy_bps))
    # With Eve off her path the leakage the UAV meets changes: the realised R_w differs from r = 0.
    assert (
        study['eve_error']['30']['path']['rate_eve_bps']['mean']
        != study['eve_error']['0']['path']['rate_eve_bps']['mean']
    )
    assert study['real_time'] == (study['largest_solve_p99_s'] < 0.1)


def test_the_doppler_study_sets_each_measurement_and_bounds_each_run_on_its_own_geometry(tmp_path):
    from isac_experiments import doppler_study

    runs, slots = 2, 30
    study, table = run_study(tmp_path, '--doppler-study', runs, slots, 1, 'doppler', 'fig6_doppler_rmse.png')
    assert list(study['range_doppler']) == [f'{s:g}' for s in doppler_study.DOPPLER_STDS_HZ]
    assert '| range | - |' in table and '| range_doppler | 2 |' in table
    # The 2 Hz setting's numbers from the plain loop and the bound, computed here.
    records = [
        run_closed_loop(
            load_scenario(
                default_scenario_path(),
                {
                    'tracker.measurement': 'range_doppler',
                    'run.echo_doppler_std_hz': 2.0,
                    'tracker.sigma_doppler_hz': 2.0,
                    'run.seed': 1 + k,
                    'run.slots': slots,
                },
            )
        )
        for k in range(runs)
    ]
    err = np.mean([r.tracking_error_m**2 for r in records])
    bound = np.mean([doppler_study.position_bound_m2(r) for r in records])
    at_2hz = study['range_doppler']['2']
    assert at_2hz['rmse_m'] == pytest.approx(np.sqrt(err), rel=1e-12)
    assert at_2hz['bound_m'] == pytest.approx(np.sqrt(bound), rel=1e-12)
    assert at_2hz['bound_m'] < study['range']['bound_m']  # the Doppler adds information
    assert set(study['targets_at_2hz']) == {
        'range_within_1.2x_bound',
        'range_doppler_within_1.2x_bound',
        'range_doppler_25pct_below_range',
    }


def test_the_association_study_counts_bobs_echo_from_the_worlds_truth(tmp_path):
    from isac_experiments import association_study

    runs, slots = 1, 40
    study, _ = run_study(tmp_path, '--association-study', runs, slots, 1, 'association', 'fig8_association.png')
    assert set(study) == {'meta', *association_study.MEASUREMENTS}
    for m in association_study.MEASUREMENTS:
        assert set(study[m]) == set(association_study.ASSOCIATIONS)
        for a in association_study.ASSOCIATIONS:
            assert list(study[m][a]) == [str(c) for c in association_study.CLUTTER_COUNTS]
            clean = study[m][a]['0']
            assert clean['bob_echo_chosen_fraction'] == 1.0 and clean['rmse_vs_clutter_free'] == 1.0
    direct = run_closed_loop(
        load_scenario(
            default_scenario_path(),
            {
                'tracker.measurement': 'range_doppler',
                'tracker.association': 'pda',
                'run.clutter_echoes': 20,
                'run.seed': 1,
                'run.slots': slots,
            },
        )
    )
    v = study['range_doppler']['pda']['20']
    assert v['bob_echo_chosen_fraction'] == pytest.approx(float(np.nanmean(direct.bob_echo_chosen)), rel=1e-12)
    assert v['rmse_m'] == pytest.approx(float(np.sqrt(np.mean(direct.tracking_error_m**2))), rel=1e-12)


def test_the_eve_study_compares_her_track_with_her_known_path_on_the_same_seeds(tmp_path):
    from isac_experiments import eve_study

    runs, slots = 2, 40
    study, table = run_study(tmp_path, '--eve-study', runs, slots, 1, 'eve', 'fig9_eve_tracking.png')
    assert '| range_doppler/prior |' in table
    assert set(study['known_path']) == set(eve_study.MEASUREMENTS)
    assert {k for k in study if k not in ('meta', 'known_path')} == {
        f'{m}/{p}' for m in eve_study.MEASUREMENTS for p in ('none', 'prior', 'prior_off')
    }

    # The paired difference against the known-path runs of the same seeds, recomputed here.
    def secrecy(overrides, k):
        return float(
            np.mean(
                run_closed_loop(
                    load_scenario(
                        default_scenario_path(),
                        {'tracker.measurement': 'range_doppler', 'run.seed': 1 + k, 'run.slots': slots, **overrides},
                    )
                ).secrecy_bps
            )
        )

    prior = {
        'eve.source': 'tracked',
        'eve.path_fallback': 0,
        'eve.prior_x_m': 650.0,
        'eve.prior_y_m': 300.0,
        'eve.prior_std_m': eve_study.PRIOR_STD_M,
    }
    gain = np.mean([secrecy(prior, k) - secrecy({}, k) for k in range(runs)])
    assert study['range_doppler/prior']['secrecy_vs_known_bps']['mean'] == pytest.approx(gain, rel=1e-9, abs=1e-6)


def test_the_sensing_study_holds_the_front_end_to_its_theory_and_flies_both_models(tmp_path):
    from isac_experiments import sensing_study

    runs, slots = 1, 40
    study, table = run_study(tmp_path, '--sensing-study', runs, slots, 2, 'sensing', 'fig10_sensing.png')
    fe = study['front_end']
    # Above the threshold the front end is at its bound; far below it, it misses the target.
    for e in fe['estimation']:
        if e['snr_db'] >= 25.0:
            assert e['missed'] == 0 and e['range_rmse_m'] <= 1.5 * e['range_crb_std_m'], e
    assert fe['estimation'][0]['missed'] > 0.9 * fe['estimation'][0]['frames']  # -5 dB
    assert all(abs(d['measured'] - d['theory']) <= 0.05 for d in fe['detection']), fe['detection']
    assert 0.5 <= fe['false_alarms']['rate'] / fe['false_alarms']['design'] <= 2.0
    assert set(study['closed_loop']) == set(sensing_study.MODELS)
    for m, by_b in study['closed_loop'].items():
        assert list(by_b) == ['1 MHz', '20 MHz']
        for b, by_a in by_b.items():
            assert list(by_a) == [f'{a:g}' for a in sensing_study.ALPHAS]
            for a, v in by_a.items():
                assert f'| {m} | {b} | {a} |' in table
                assert 0.0 <= v['bob_echo_taken_fraction'] <= 1.0 and v['mean_secrecy_mbps'] >= 0.0
    # The measurement model has Bob's echo in every slot, whatever alpha: the oracle.
    assert all(
        v['bob_echo_taken_fraction'] == 1.0
        for by_a in study['closed_loop']['measurement'].values()
        for v in by_a.values()
    )


def test_the_sensing_planner_study_keeps_bob_seen_where_the_papers_planner_loses_him(tmp_path):
    from isac_experiments import sensing_planner_study as study_module

    runs, slots = 1, 150
    study, table = run_study(
        tmp_path, '--sensing-planner-study', runs, slots, 2, 'sensing_planner', 'fig11_sensing_planner.png'
    )
    period = study['tracking_period_slots']
    by_mode = study['by_mode']
    assert list(by_mode) == [study_module.mode_label(m) for m in study_module.MODES]
    for label, by_a in by_mode.items():
        assert list(by_a) == [f'{a:g}' for a in study_module.ALPHAS]
        for a, v in by_a.items():
            assert f'| {label} | {a} |' in table
            assert 0.0 <= v['bob_echo_taken_fraction'] <= 1.0 and v['longest_gap_slots'] >= 0
            assert 0.0 < v['solve_time_median_ms'] <= v['solve_time_p99_ms']
    paper, kept = by_mode['paper (none)'], by_mode['bob, 3 m']
    assert all(v['secrecy_minus_paper_mbps_ci95'][0] == 0.0 for v in paper.values())  # the reference itself
    # With the Doppler the paper's planner with the Doppler is the reference, and the range rate's
    # count is paired with the range's alone (its own table).
    assert all(v['secrecy_minus_paper_mbps_ci95'][0] == 0.0 for v in by_mode['+Doppler: paper (none)'].values())
    counted, alone = (
        by_mode['+Doppler: bob, 3 m, with the range rate'],
        by_mode["+Doppler: bob, 3 m, the range's alone"],
    )
    assert '## Counting the range rate' in table
    for a, v in counted.items():
        d = v['secrecy_minus_range_alone_mbps_ci95'][0]
        assert d == pytest.approx(v['mean_secrecy_mbps'] - alone[a]['mean_secrecy_mbps'], abs=1e-12)
        assert f'| +Doppler: bob, 3 m, with the range rate | {a} | {d:+.4f}' in table
    assert all('secrecy_minus_range_alone_mbps_ci95' not in v for v in alone.values())
    # alpha = 0 flies the paper's planner out of the radar's reach of Bob; the tracking-aware one
    # keeps his echo within every tracking period.
    assert paper['0']['longest_gap_slots'] > period and paper['0']['bob_echo_taken_fraction'] < 0.9
    assert kept['0']['longest_gap_slots'] <= period and kept['0']['bob_echo_taken_fraction'] > 0.9
    # Finding Eve: every measurement and setting, the known path the reference of its measurement.
    find_eve = study['find_eve']
    assert list(find_eve) == list(study_module.EVE_MEASUREMENTS)
    assert '## Finding Eve' in table
    for measurement, by_setting in find_eve.items():
        assert list(by_setting) == list(study_module.EVE_SETTINGS)
        assert by_setting['known_path']['secrecy_minus_known_path_kbps_ci95'][0] == 0.0
        assert by_setting['none']['secrecy_minus_none_kbps_ci95'][0] == 0.0
        for setting, v in by_setting.items():
            assert f'| {measurement} | {"her known path" if setting == "known_path" else setting} |' in table
            if setting != 'known_path':
                assert 0 <= v['runs_found'] <= runs and len(v['eve_error_median_per_slot_m']) == slots
                # Only the modes that search for her do, and not in every slot: they stop once she is found.
                searches = setting in ('eve', 'both')
                assert (0.0 < v['searching_fraction'] < 1.0) if searches else v['searching_fraction'] == 0.0
    # With the Doppler the search finds her within these 150 slots (the default seed's run; the paper's planner
    # against her track does too: the study's 20 runs say what it costs, docs/studies.md).
    assert find_eve['range_doppler']['eve']['runs_found'] == runs


def test_the_jammer_study_pairs_each_jammer_with_the_isac_uav_alone_on_the_same_seeds(tmp_path):
    from isac_experiments import jammer_study

    runs, slots = 2, 60
    study, table = run_study(tmp_path, '--jammer-study', runs, slots, 2, 'jammer', 'fig12_jammer.png')
    assert list(study['by_eve']) == list(jammer_study.EVES)
    alone = jammer_study.label(jammer_study.ALONE)
    for eve, by_alpha in study['by_eve'].items():
        assert list(by_alpha) == [f'{a:g}' for a in jammer_study.ALPHAS]
        for alpha, by_setting in by_alpha.items():
            assert list(by_setting) == [jammer_study.label(p) for p in jammer_study.jammers()]
            assert by_setting[alone]['secrecy_minus_alone_mbps_ci95'][0] == 0.0  # the reference itself
            for name, v in by_setting.items():
                assert f'| {eve.replace("_", " ")} | {alpha} | {name} |' in table
                assert 0.0 <= v['mean_jammer_power_mw'] <= 100.0  # 20 dBm, the largest power of the study
                if name == alone:
                    assert math.isnan(v['median_jammer_to_eve_m'])
                else:
                    assert v['median_jammer_to_eve_m'] >= 0.0 and v['median_jammer_to_bob_m'] >= 0.0
        # alpha = 1 weighs Bob's rate alone: a jammer can only take from it, and keeps silent.
        for v in by_alpha['1'].values():
            assert v['mean_jammer_power_mw'] == 0.0 and v['secrecy_minus_alone_mbps_ci95'][0] == pytest.approx(
                0.0, abs=1e-9
            )
    # At the paper's alpha, with Eve's path known, a 10 dBm jammer lifts the secrecy (measured over
    # 20 runs of 300 slots: docs/jammer.md).
    assert study['by_eve']['known_path']['0.5']['jammer, 10 dBm']['secrecy_minus_alone_mbps_ci95'][0] > 0.5
