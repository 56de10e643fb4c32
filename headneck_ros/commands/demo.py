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
``headneck demo``: the main job, and a run that checks its own output.

By default it runs the ROS 2 demo: the simulator, load_input and recorder nodes in their own
processes on a private ROS domain (localhost-only discovery); an :class:`Observer` node in this
process waits until the recorder reports ``joint_states`` and ``head_accel`` messages arriving
and load_input reports that it follows the simulation clock with the simulator and the recorder
matched on ``simulator/wrench``; then it publishes the default impact (400 N, 10 ms half-sine at
the head COM, headneck_ros.loads.Impact) on ``load_input/impact`` exactly once, follows the run
for ``t_end`` s of simulation time after the pulse start, stops every process (the recorder
closes its bag on SIGINT), analyses the bag (``headneck analyze``) and checks it
(:func:`headneck_ros.run_checks.check_run`): the bag covers the impact window, holds every input
sample and its peaks equal the live ones within 1%. Every non-zero exit prints one line saying
why. With ``--offline`` it solves the default impact with DTM and RK4 in this process, prints the
comparison and writes a plot: no ROS needed.
"""

import csv
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

from headneck_ros import loads, params, plots, run_checks, solvers, validation
from headneck_ros.errors import HeadneckError
from headneck_ros.nodes import dds
import numpy as np

NS = 1_000_000_000
# (name, python module, extra arguments): started in this order, stopped in reverse.
# ``{bag}`` is replaced by the bag folder of the run.
PROCESSES = [
    ('simulator', 'headneck_ros.nodes.simulator', []),
    ('load_input', 'headneck_ros.nodes.load_input', []),
    ('recorder', 'headneck_ros.nodes.recorder', ['--ros-args', '-p', 'output:={bag}']),
]
# Wall s for the nodes to come up and the recording to start (the first run of a fresh install
# also compiles the numba kernels).
START_TIMEOUT = 60.0
FOLLOW_TIMEOUT = 20.0   # wall s for the run to reach t_end (plus t_end)
STOP_TIMEOUT = 5.0      # wall s for a node to exit after SIGINT
IMPACT_FORCE = 400.0    # N, force.x of the default impact (headneck_ros.loads.Impact)
PERIOD_NS = 1_000_000   # the simulator's default output period (publish_rate 1 kHz)


def add_arguments(parser):
    parser.add_argument('--offline', action='store_true',
                        help='solve the default impact with DTM and RK4 without ROS')
    parser.add_argument('--t-end', type=float, default=1.0, help='simulated time, s (default 1)')
    parser.add_argument('--output', metavar='DIR', default='demo_output',
                        help='folder for the runs (default demo_output): each run writes '
                             'DIR/run_<date>_<time>/ with the bag, plots and logs')


def offline(t_end, plot):
    """Solve the default impact with DTM and RK4, print the comparison, write ``plot``."""
    impact = [loads.Impact()]
    results = {}
    for method in ('dtm', 'rk4'):
        run = validation.with_method(params.RunParams(), method)
        start = time.perf_counter()
        results[method] = solvers.solve(run, impact, t_end)
        elapsed = time.perf_counter() - start
        res = results[method]
        print(f'{method}: {res.steps} steps, {res.fallbacks} RK4 fallbacks, '
              f'{elapsed * 1e3:.1f} ms, peak |psi| {np.abs(res.x[:, 1]).max():.6f} rad, '
              f'peak |head omega| {np.abs(res.kinematics["head_omega"]).max():.4f} rad/s')
    diff = np.abs(results['dtm'].x - results['rk4'].x).max()
    print(f'max |DTM - RK4| over the state: {diff:.3e} '
          f'(RK4 h = {params.SolverOptions().rk4_step:g} s)')
    series = {name.upper(): {'xi (rad)': (res.t, res.x[:, 0]), 'psi (rad)': (res.t, res.x[:, 1]),
                             'chi (m)': (res.t, res.x[:, 2]),
                             'head alpha (rad/s^2)': (res.t, res.kinematics['head_alpha'])}
              for name, res in results.items()}
    plots.plot_histories(plot, series, 'Default impact: DTM and RK4')
    print(f'plot: {plot}')
    return 0


def demo_domain():
    """Return a ROS domain id in [150, 230) that no other demo, benchmark or test holds."""
    return dds.reserve_domain(150, 230)


def start_processes(domain, logs, bag):
    """Start the PROCESSES on ``domain``, logs in ``logs``; return [(name, Popen, log)]."""
    # PYTHONFAULTHANDLER: a node that does not stop is sent SIGABRT, which writes the stacks of
    # its threads into its log.
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1', PYTHONFAULTHANDLER='1')
    procs = []
    for name, module, args in PROCESSES:
        args = [arg.replace('{bag}', bag) for arg in args]
        log = os.path.join(logs, f'{name}.log')
        with open(log, 'w') as stream:
            procs.append((name, subprocess.Popen([sys.executable, '-m', module, *args], env=env,
                                                 stdout=stream, stderr=subprocess.STDOUT), log))
    return procs


def stop_processes(procs):
    """
    SIGINT every process (reverse order); return {name: exit code or 'killed'}.

    A process still running STOP_TIMEOUT s after the signal gets SIGABRT (its thread stacks
    go to its log, see :func:`start_processes`), then SIGKILL.
    """
    for _, proc, _ in reversed(procs):
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + STOP_TIMEOUT
    codes = {}
    for name, proc, _ in reversed(procs):
        try:
            codes[name] = proc.wait(max(deadline - time.monotonic(), 0.0))
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGABRT)
            try:
                proc.wait(2.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(STOP_TIMEOUT)
            codes[name] = 'killed'
    return codes


def _last_line(path):
    try:
        with open(path, errors='replace') as stream:
            lines = [line.strip() for line in stream if line.strip()]
    except OSError:
        return ''
    return lines[-1] if lines else ''


def _follow(domain, t_end):
    """Run the observer part: wait, inject, follow; return (start, end, joints, accel, samples)."""
    from headneck_ros.nodes.observer import Observer, RECORDER, SIMULATOR
    obs = Observer(domain)
    try:
        if not obs.wait(lambda: not obs.waiting_for(), START_TIMEOUT):
            raise HeadneckError(f'still waiting for {obs.waiting_for()} after '
                                f'{START_TIMEOUT:g} s (ROS domain {domain})')
        start, samples = obs.inject(IMPACT_FORCE)
        end = start + int(round(t_end * NS))
        if not obs.wait(lambda: min(obs.latest_ns(obs.joints), obs.latest_ns(obs.accel)) >= end,
                        FOLLOW_TIMEOUT + t_end):
            raise HeadneckError(f'joint_states did not reach {t_end:g} s after the impact')
        # Stop only once the recorder has every input sample: none may be in flight.
        obs.wait(lambda: obs.count(RECORDER, '/simulator/wrench received') >= samples, 5.0)
        # The simulator's diagnostics (1 Hz) of a time after the window: did it take every sample?
        obs.wait(lambda: float(obs.value(SIMULATOR, 'stamp', 0)) * NS >= end, 3.0)
        rejected = obs.count(SIMULATOR, 'rejected')
        joints, accel = obs.joint_window(start, end), obs.accel_window(start, end)
    finally:
        obs.close()
    return start, end, joints, accel, samples, rejected


def run_demo(t_end=1.0, output=None, out=sys.stdout):
    """
    Run the ROS 2 demo; return 0 when every process ended cleanly and the bag is correct.

    Parameters
    ----------
    t_end : float
        Simulated s to follow after the impact start (> 0).
    output : str, optional
        Folder (created) for the recorded bag ``bag/``, ``joint_states.csv`` (the followed
        joint states: stamp_s, xi, psi, chi, dxi, dpsi, dchi), ``analysis.png`` and the node
        logs ``<name>.log``; None: a temporary folder, removed at the end.
    out : file
        Where the report goes.

    Returns
    -------
    int
        0 on success, 1 when a process failed or the bag is wrong (one line says why).

    Raises
    ------
    HeadneckError
        The nodes did not come up, or did not take or send the impact.

    """
    if not t_end > 0 or not math.isfinite(t_end):
        raise HeadneckError(f't_end={t_end} must be a finite number > 0 s')
    if output is None:
        with tempfile.TemporaryDirectory(prefix='headneck_demo_') as folder:
            return run_demo(t_end, folder, out)
    try:
        os.makedirs(output, exist_ok=True)
    except OSError as error:
        raise HeadneckError(f'cannot create {output}: {error.strerror}') from None
    bag_path = os.path.join(output, 'bag')
    if os.path.exists(bag_path):
        raise HeadneckError(f'{bag_path} exists: choose another --output folder or remove it')
    from headneck_ros.nodes import dds
    dds.use_default_profile()
    domain = demo_domain()
    began = time.monotonic()
    procs = start_processes(domain, output, bag_path)
    try:
        start, end, joints, accel, samples, rejected = _follow(domain, t_end)
    finally:
        codes = stop_processes(procs)
    live = run_checks.live_peaks(joints, accel)
    _report(out, start, t_end, joints, live, samples)
    _write_csv(os.path.join(output, 'joint_states.csv'), joints, out)
    print(f'processes ended: {", ".join(f"{n} {c}" for n, c in codes.items())}; '
          f'{time.monotonic() - began:.1f} s', file=out)
    problems = [f'{name} did not exit within {STOP_TIMEOUT:g} s of SIGINT (its stacks: {log})'
                if codes[name] == 'killed' else
                f'{name} exited with {codes[name]}: {_last_line(log) or "no output"}'
                for name, _, log in procs if codes[name] != 0]
    if rejected:
        problems.append(f'the simulator rejected {rejected} input samples (see simulator.log): '
                        'the impact did not act as it was sent')
    from headneck_ros.bag import read_bag
    from headneck_ros.commands import analyze
    print(f'\nrecorded bag {bag_path}:', file=out)
    if analyze.run([bag_path], plot=os.path.join(output, 'analysis.png'), stdout=out):
        problems.append(f'the recorded bag {bag_path} could not be analysed')
    else:
        problems += run_checks.check_run(read_bag(bag_path), start, end, PERIOD_NS, samples,
                                         live)
    if problems:
        for problem in problems:
            print(f'headneck demo: error: {problem}', file=sys.stderr)
        return 1
    print(f'\ncheck: the bag covers the impact window {start / NS:.3f}..{end / NS:.3f} s '
          f'without a gap, holds all {samples} input samples, and its peaks equal the live '
          f'ones within {run_checks.PEAK_TOLERANCE:.0%}', file=out)
    return 0


def _report(out, start, t_end, joints, live, samples):
    print(f'impact: {IMPACT_FORCE:g} N, 10 ms half-sine at the head COM, at stamp '
          f'{start / NS:.3f} s ({samples} samples); followed {len(joints)} joint states over '
          f'{t_end:g} s', file=out)
    t0 = start / NS
    angle = live['angle']
    print(f'peak head angle (xi + psi): {angle:.4f} rad ({math.degrees(angle):.2f} deg) at '
          f'{live["angle_t"] - t0:.4f} s', file=out)
    print(f'peak head angular velocity: {live["omega"]:.3f} rad/s at '
          f'{live["omega_t"] - t0:.4f} s', file=out)
    print(f'peak head angular acceleration: {live["alpha"]:.1f} rad/s^2 at '
          f'{live["alpha_t"] - t0:.4f} s', file=out)


def _write_csv(path, joints, out):
    with open(path, 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(['stamp_s', 'xi', 'psi', 'chi', 'dxi', 'dpsi', 'dchi'])
        writer.writerows([(row[0] / NS, *row[1:]) for row in joints])
    print(f'wrote {path}', file=out)


def main(args):
    os.makedirs(args.output, exist_ok=True)
    if args.offline:
        return offline(args.t_end, os.path.join(args.output, 'dtm_vs_rk4.png'))
    return run_demo(t_end=args.t_end,
                    output=os.path.join(args.output, time.strftime('run_%Y%m%d_%H%M%S')))
