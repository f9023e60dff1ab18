"""sensor_study: the sensor study as a study on Dask, measured from each run's true states."""

import os

from conftest import ROOT
from passive_compensation_ros.studies import batch, sensor_study
from passive_compensation_ros.studies.study import engine
import pytest

pytest.importorskip('pyarrow', reason='the study results are Parquet: pip install pyarrow')
FIG6 = str(ROOT / 'config' / 'fig6_lines.yaml')


def test_a_few_cases_through_the_ros_loop_on_two_workers(tmp_path, capfd):
    """Three of the 31 cases, 0.5 s at 100 Hz; the table, the figure, a row per run."""
    doc = sensor_study.spec(FIG6, rates=(100.0,), duration=0.5)
    cases = doc['study']['cases']
    # exact; 2^16 counts + observer; position noise + observer
    doc['study']['cases'] = [cases[0], cases[12], cases[-1]]
    out = str(tmp_path / 'sensors')
    rc = batch.study_batch(doc, out, 'sensor_study', sensor_study.rows_of, sensor_study.table,
                           sensor_study.figure, workers=2, progress=False)
    assert rc == 0
    rows = {(r['sensor'], r['source']): r for r in sensor_study.rows_of(engine.read_results(out))}
    assert len(rows) == 3 and all(os.path.isfile(r['path']) for r in rows.values())
    exact = rows[('exact', 'measured')]
    # The energy mode with the exact state: at 100 Hz it keeps U_k to 2.9e-6 over 20 s (compare);
    # 1e-5 leaves room for 0.5 s of lockstep run, far below plain hold's 1e-2.
    assert exact['true_kinetic_drift'] < 1e-5
    # injected: the most work the commands did beyond the start; never below the start's 0
    assert all(r['injected_J'] >= 0.0 for r in rows.values())
    text = capfd.readouterr().out
    assert text.count('| 100 Hz |') == 3 and os.path.getsize(f'{out}/sensor_study.png') > 10_000
