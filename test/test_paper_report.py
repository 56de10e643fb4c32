# Copyright 2026 headneck_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""headneck study --paper: the report's structure, its numbers against direct runs, the rules."""

import pathlib
import re

from headneck_ros import cli, paper_claims, paper_reasons, params, run_keys, run_metrics
import numpy as np
import pytest

SEED = pathlib.Path('/work/shared/seed/000_c16843a43dc3b096.txt')
SUBSET = ('fig13_head_inertia', 'activation_alpha', 'activation_risk')


@pytest.fixture(scope='module')
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp('paper')
    rc = cli.main(['study', '--paper', '--only', *SUBSET, '-o', str(out / 'figs'),
                   '--report', str(out / 'claims.md')])
    assert rc == 0
    return out, (out / 'claims.md').read_text(encoding='utf-8')


def sections(text):
    parts = re.split(r'\n<a id="([a-z0-9_]+)"></a>\n', text)
    return dict(zip(parts[1::2], parts[2::2]))


def test_every_claim_has_quote_study_table_measure_verdict_reason(report):
    out, text = report
    assert text.startswith("# The paper's parametric claims, measured")
    assert 'headneck study --paper --only' in text
    found = sections(text)
    assert list(found) == list(SUBSET)
    for name, body in found.items():
        claim = paper_claims.by_name([name])[0]
        assert f'> "{claim.quote}"' in body
        assert f'`headneck study {claim.key} --values' in body
        assert re.search(r'\*\*Verdict: (supported|partly|contradicted)\.\*\*', body)
        assert '**Measured**' in body and '**Why.**' in body
        link = re.search(r'\[figure\]\(([^)]+)\)', body).group(1)
        assert (out / link).is_file(), link  # relative to the report
        assert f'| [{claim.subject}](#{name}) |' in text
    assert (out / 'figs' / 'activation_alpha.csv').is_file()


def table_rows(body):
    lines = [ln for ln in body.splitlines() if ln.startswith('|')]
    head = [c.strip() for c in lines[0].strip('|').split('|')]
    return head, [[c.strip() for c in ln.strip('|').split('|')] for ln in lines[2:]]


def test_table_numbers_equal_a_direct_computation(report):
    body = sections(report[1])['fig13_head_inertia']
    head, rows = table_rows(body)
    assert head[0] == 'model.head_inertia'
    names = [h.split(' ')[0] for h in head[1:]]
    assert len(rows) == 5
    for row in (rows[0], rows[-1]):
        value = float(row[0])
        ref = run_metrics.dense_metrics(params.from_flat({'model.head_inertia': value}),
                                        run_keys.apply({}).loads(), 1.0).values
        for name, cell in zip(names, row[1:]):
            assert cell == f'{ref[name]:.4g}', (value, name)


def test_activation_numbers_and_verdicts_equal_a_direct_computation(report):
    found = sections(report[1])
    alpha = [run_metrics.dense_metrics(params.RunParams(), run_keys.apply(
        {'activation': u}).loads(), 1.0).values['peak_head_alpha'] for u in (0.0, 1.0)]
    change = 100.0 * (alpha[1] / alpha[0] - 1.0)
    assert f'`peak_head_alpha` {alpha[0]:.4g} → {alpha[1]:.4g} rad/s^2 ({change:+.1f} %' \
        in found['activation_alpha']
    verdict = 'contradicted' if change >= 0 else None
    if verdict:
        assert '**Verdict: contradicted.**' in found['activation_alpha']


def test_impact_alpha_equals_the_model_with_free_joints():
    free = {'model.stiffness': [0.0, 0.0, 0.0], 'model.damping': [0.0, 0.0, 0.0],
            'model.gravity': 0.0, 'model.rom_moment': [0.0, 0.0]}
    for extra in ({}, {'model.neck_length': 0.16, 'model.head_inertia': 0.05}):
        run = params.from_flat({**free, **extra})
        got = run_metrics.dense_metrics(run, run_keys.apply({}, run).loads(), 0.1).values
        assert got['peak_head_alpha'] == pytest.approx(
            paper_reasons.impact_alpha(run.model, 400.0), rel=2e-3)


def test_upright_margin_crosses_zero_where_the_loaded_head_falls():
    assert paper_reasons.upright_margin(params.ModelParams()) == pytest.approx(2.0985, abs=1e-4)
    assert paper_reasons.upright_margin(params.ModelParams(head_load_mass=1.0)) < 0.0


class FakeStudy:
    def __init__(self, values, **metrics):
        self.values = values
        self._metrics = metrics

    def metric(self, name):
        return np.array(self._metrics[name], dtype=float)


@pytest.mark.parametrize('expect, series, verdict', [
    ('increase', [1.0, 1.5, 2.0], 'supported'),
    ('increase', [2.0, 1.5, 1.0], 'contradicted'),
    ('none', [1.0, 1.05, 1.02], 'supported'),
    ('none', [1.0, 1.2, 1.3], 'contradicted'),
    ('none', [1.0, 1.15, 1.2], 'partly'),
    ('slight', [1.0, 1.2, 1.1], 'supported'),
    ('slight', [1.0, 1.6, 1.1], 'contradicted'),
    ('significant', [1.0, 1.01, 1.02], 'contradicted'),
    ('reduce_20', [1.0, 0.9, 0.8], 'supported'),
    ('reduce_20', [1.0, 1.2, 1.5], 'contradicted'),
    ('reduce_20', [1.0, 0.7, 0.5], 'partly'),
])
def test_judge_rules(expect, series, verdict):
    claim = paper_claims.Claim('x', 'Fig. 0', 's', 'q', 'w', 'model.body_mass', (1, 2, 3), 'r',
                               expect, ('peak_xi',))
    assert paper_claims.judge(claim, FakeStudy([1, 2, 3], peak_xi=series))[0] == verdict


@pytest.mark.skipif(not SEED.is_file(), reason='the seed paper is not on this machine')
def test_quotes_are_verbatim_from_the_paper():
    paper = ' '.join(SEED.read_text(encoding='utf-8').split())
    for claim in paper_claims.CLAIMS:
        for part in claim.quote.split(' ... '):
            assert ' '.join(part.split()) in paper, claim.name


def test_the_committed_report_matches_a_fresh_run(report):
    """docs/paper_claims.md is generated: its tables and verdicts equal this run's."""
    committed = pathlib.Path(__file__).resolve().parents[1] / 'docs' / 'paper_claims.md'
    docs = sections(committed.read_text(encoding='utf-8'))
    for name, body in sections(report[1]).items():
        assert table_rows(docs[name]) == table_rows(body), name
        verdict = re.search(r'\*\*Verdict: [a-z]+\.\*\*', body).group(0)
        assert verdict in docs[name], name
