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

"""
``headneck study --paper``: run the studies of the paper's claims and write REPORT.md.

No ROS. :func:`run_claims` runs each study of :data:`headneck_ros.paper_claims.CLAIMS` once
(claims that test the same study share it) and judges every claim; :func:`write_report` writes,
per study, ``<name>.csv`` and ``<name>.png`` (:mod:`headneck_ros.study`) and the report: for each
claim the quoted sentence, the command that reproduces its study, a table of metrics per value,
the measured effect, the verdict and the physical reason, with every number computed here
(:mod:`headneck_ros.paper_reasons` computes the reasons' own).
"""

import os
import pathlib

from headneck_ros import paper_claims, paper_reasons, run_keys, run_metrics, study
from headneck_ros.errors import HeadneckError

TABLE = ('peak_xi', 'peak_psi', 'peak_chi', 'peak_head_alpha', 'peak_head_omega', 'hic15',
         'bric', 'damage', 'peak_neck_moment', 'peak_neck_axial')
"""The metrics of each claim's table (the judged ones are added when not among them)."""

PLOT_METRICS = ('peak_xi', 'peak_psi', 'peak_chi', 'peak_head_alpha', 'peak_head_omega',
                'hic15', 'bric', 'peak_neck_moment')
"""The metrics plotted against the value in the report's figures (small PNGs)."""

FIGURE_DPI = 60
"""Resolution of the report's figures; they are also stored with a 64-colour palette."""


def fmt(value):
    """Return a number as the report prints it: 4 significant digits."""
    return f'{value:.4g}'


def percent(fraction):
    """Return a signed percentage, one decimal: ``+57.8 %``."""
    return f'{100.0 * fraction:+.1f} %'


def run_claims(claims=None, base=None, progress=None):
    """
    Run the study of each claim (once per distinct study) and judge it.

    Parameters
    ----------
    claims : sequence of paper_claims.Claim, optional
        Default: all of them.
    base : run_keys.Case, optional
        The base run, impact and activation (default: the defaults, the default impact).
    progress : callable, optional
        Called with a line of text as each study starts.

    Returns
    -------
    tuple
        ``(results, names)``: ``(claim, study, verdict, trends)`` per claim, in order
        (paper_claims.judge), and the file name of each study (its first claim's name) by
        ``Claim.study_id``.

    """
    claims = list(paper_claims.CLAIMS if claims is None else claims)
    base = base if base is not None else run_keys.apply({})
    studies, out = {}, []
    for claim in claims:
        if claim.study_id not in studies:
            if progress:
                progress(f'{claim.name}: {claim.key} = {" ".join(map(fmt, claim.values))}')
            case = run_keys.apply(claim.base, base.run, base.impact, base.activation)
            studies[claim.study_id] = (claim.name, study.run_study(claim.key, claim.values,
                                                                   case, claim.t_end))
        verdict, trends = paper_claims.judge(claim, studies[claim.study_id][1])
        out.append((claim, studies[claim.study_id][1], verdict, trends))
    return out, {sid: name for sid, (name, _) in studies.items()}


def command(claim):
    """Return the ``headneck study`` command line that runs the claim's study."""
    sets = ' '.join(f'--set {k}={v:g}' for k, v in claim.base.items())
    words = ['headneck study', claim.key, '--values', *map(fmt, claim.values)]
    if claim.base:
        words.append(sets)
    if claim.t_end != 1.0:
        words.append(f'--t-end {claim.t_end:g}')
    return ' '.join(words)


def table(claim, result):
    """Return the Markdown table of a study: the value, then the TABLE metrics (signed)."""
    names = list(TABLE) + [m for m in claim.judged if m not in TABLE]
    head = [claim.key] + [f'{m} ({run_metrics.UNITS[m]})' for m in names]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for r in result.runs:
        cells = [fmt(r.value)] + [fmt(r.metrics.values[m]) for m in names]
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def measured(claim, result, trends):
    """Return the measured effect of the judged metrics, first -> last value, as text."""
    parts = []
    for name, (kind, spread, change) in trends.items():
        v = result.metric(name)
        unit = run_metrics.UNITS[name]
        unit = '' if unit == '1' else f' {unit}'
        parts.append(f'`{name}` {fmt(v[0])} → {fmt(v[-1])}{unit} '
                     f'({percent(change)}, spread {100 * spread:.1f} %, {kind})')
    text = (f'from {claim.key} = {fmt(claim.values[0])} to {fmt(claim.values[-1])}: '
            + '; '.join(parts) + '.')
    if claim.expect == 'conserved':
        ratios = [paper_claims.decay_ratio(r.result) for r in result.runs]
        text += (' Largest |ξ| over the last second over that of the first: '
                 + ', '.join(f'{fmt(r)} (ξ(0) = {fmt(v)} rad)'
                             for r, v in zip(ratios, result.values)) + '.')
    return text


HEADER = """\
# The paper's parametric claims, measured

Generated by `{command}`; do not edit by hand. Each study's figure (time histories of ξ, ψ, χ
and the head angular acceleration per value, as in the paper's Figs 8–15, then metrics against
the value) and CSV (`headneck study`'s columns) are linked from its section.

**Model and load.** The `full` model with the parameters of `config/headneck.yaml` (Table 1
masses, lengths and inertias; joint stiffness, damping, activation gains and range-of-motion
stops of README "Parameters" and "Range of motion"), starting upright at rest, under the
default impact of `headneck simulate`: {impact}, from t = {start:g} s; each run to t = 1 s
unless its command says otherwise. The paper's own figures are driven by a constant or Fourier
forcing whose amplitudes it does not give (README "The model"), so an impact stands in for its
"forcing function"; the paper prints no ranges for Figs 8–15 either, so each range below is
chosen, around Table 1, and says why.

**Metrics** (`run_metrics.METRIC_KEYS`, from the DTM's dense output, exact): `peak_*` are
signed peaks (the value of largest magnitude); `peak_chi` is the torso translation χ, which the
paper calls the linear displacement of the head (its Fig. 6, Table 4). A free torso drifts after
an impact, so `peak_chi` is its value at the end of the run.

**Verdicts** read the magnitudes of the judged metrics, over the values in order: *up* or
*down* when every step moves them that way and the change exceeds {change:.0f} % of the first
value, *flat* when their spread (max − min) stays within {change:.0f} %, *mixed* otherwise; a
spread above {large:.0f} % is a large effect. A claim of an increase is supported when every
judged metric goes up and contradicted when none does; "no significant effect" is supported
when every one is flat and contradicted by a large effect; "slight" is supported below
{large:.0f} % and contradicted above {twice:.0f} %; "significant" needs one metric that is not
flat; "reduced by 20 %" is supported for −10 to −30 % and contradicted by no reduction; anything
between is *partly* (`headneck_ros/paper_claims.py`, `judge`).

**The head's angular acceleration under a pulse at its COM.** The force has no moment about
the head COM, so only the neck's reaction R at the head–neck joint turns the head:
H_zz α = −h R. The neck, pivoting at its base, meets R with its apparent mass at the joint,
m_app = N_zz/L² + m_N/4, and the joint moves with the head, a_joint = a_COM − h α; with
m_H a_COM = F + R this gives, upright with free joints,
α = h F / (m_H H_zz (1/m_app + 1/m_H + h²/H_zz)) (`paper_reasons.impact_alpha`): {alpha_est}
rad/s² at the peak of the default impact, against {alpha_model} rad/s² for the model, whose
joint dampers resist the joint's motion too. Whatever makes the joint harder to move (a heavier
or stiffer neck, a shorter one, damping, activation) or the head easier to turn (a smaller
H_zz, a longer h) raises the head's angular acceleration.
"""


def _link(target, report_dir):
    return pathlib.Path(os.path.relpath(target, report_dir)).as_posix()


def render(results, names, outdir, report_dir, command_line, base):
    """Return the report text of ``run_claims``' results."""
    imp = base.impact
    impact = (f'{fmt(imp.force[0])} N forward, {imp.duration * 1e3:g} ms {imp.shape} '
              f'at the head COM')
    alpha_model = run_metrics.dense_metrics(base.run, base.loads(), 1.0).values[
        'peak_head_alpha']
    text = [HEADER.format(command=command_line, impact=impact, start=imp.start,
                          alpha_est=fmt(paper_reasons.impact_alpha(base.run.model,
                                                                   imp.force[0])),
                          alpha_model=fmt(alpha_model),
                          change=100 * paper_claims.CHANGE, large=100 * paper_claims.LARGE,
                          twice=200 * paper_claims.LARGE)]
    text.append('## Summary\n')
    text.append('| claim | figure | study | verdict |')
    text.append('|---|---|---|---|')
    for claim, _, verdict, _ in results:
        text.append(f'| [{claim.subject}](#{claim.name}) | {claim.figure} | `{claim.key}` '
                    f'{fmt(claim.values[0])}–{fmt(claim.values[-1])} | **{verdict}** |')
    for claim, result, verdict, trends in results:
        name = names[claim.study_id]
        png = _link(pathlib.Path(outdir) / f'{name}.png', report_dir)
        csv = _link(pathlib.Path(outdir) / f'{name}.csv', report_dir)
        text += [f'\n<a id="{claim.name}"></a>\n## {claim.figure}: {claim.subject}\n',
                 f'> "{claim.quote}" ({claim.where})\n',
                 f'**Study**: `{command(claim)}` ([figure]({png}), [CSV]({csv})). '
                 f'Range: {claim.range_note}.\n',
                 table(claim, result) + '\n',
                 f'**Measured** {measured(claim, result, trends)}\n',
                 f'**Verdict: {verdict}.**\n',
                 f'**Why.** {paper_reasons.reason(claim, result, base)}\n']
    return '\n'.join(text)


def write_report(outdir, report=None, claims=None, base=None, command_line=None,
                 progress=None):
    """
    Run the claims' studies and write their CSVs, PNGs and the report.

    Parameters
    ----------
    outdir : str or pathlib.Path
        Directory of the figures and CSVs (created).
    report : str or pathlib.Path, optional
        The report file (default ``outdir/REPORT.md``); its links are relative to it.
    claims : sequence of paper_claims.Claim, optional
        Default: all.
    base : run_keys.Case, optional
        Base run, impact and activation.
    command_line : str, optional
        The command shown as the report's origin.
    progress : callable, optional
        Called with a line per study.

    Returns
    -------
    tuple
        (report path, run_claims' results).

    """
    outdir = pathlib.Path(outdir)
    report = pathlib.Path(report) if report else outdir / 'REPORT.md'
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        report.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise HeadneckError(f'cannot create {outdir}: {error.strerror}') from None
    base = base if base is not None else run_keys.apply({})
    results, names = run_claims(claims, base, progress)
    written = set()
    for claim, result, _, _ in results:
        name = names[claim.study_id]
        if name in written:
            continue
        written.add(name)
        study.write_csv(outdir / f'{name}.csv', result)
        study.plot_study(outdir / f'{name}.png', result, f'{claim.figure}: {claim.subject}',
                         PLOT_METRICS, dpi=FIGURE_DPI, palette=64)
    text = render(results, names, outdir, report.parent,
                  command_line or f'headneck study --paper -o {outdir}', base)
    try:
        report.write_text(text, encoding='utf-8')
    except OSError as error:
        raise HeadneckError(f'cannot write {report}: {error.strerror}') from None
    return report, results
