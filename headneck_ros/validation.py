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
DTM against RK4 in the layout of the paper's Tables 2-4, and the DTM/RK4 impact comparison.

The paper's tables (t = 0..10 s) cannot be reproduced: their inputs (a, b, c, omega, F) are not
given and a single power series about t = 0, kept to t^3 as in eqs. 49-56, diverges long before
t = 10 s (DESIGN.md section 3). What can be reproduced is the comparison they make: the same
printed precision, DTM (multi-step, here) against RK4. The validation case starts from the
tables' t = 0 values, (xi, psi, chi) = (3.0, 0.36012341, -1.0), at rest, under a one-term
Fourier forcing of eq. 24 on each equation, with the paper's joints: linear, without the
range-of-motion stops (xi = 3 rad is far past them; the stop torque there, e^69 N m, is not a
model of anything).
"""

from dataclasses import replace

from headneck_ros import loads, params, solvers
import numpy as np

TABLE_TIMES = np.arange(11.0)
CASE_POSITION = (3.0, 0.36012341, -1.0)
CASE_OMEGA = 1.0                   # rad/s, forcing frequency (eq. 24)
CASE_FORCING = (0.5, 0.1, 10.0)    # a_1 of each equation: N m, N m, N
RK4_STEP = 1e-3                    # s


def validation_case(variant):
    """Return (RunParams, loads) of the Tables 2-4 comparison for a model variant."""
    run = params.RunParams(model=params.ModelParams(variant=variant, rom_moment=(0.0, 0.0)),
                           initial=params.InitialState(position=CASE_POSITION))
    forcing = [loads.FourierForcing(i, CASE_OMEGA, a=(amp,), b=(0.0,))
               for i, amp in enumerate(CASE_FORCING)]
    return run, forcing


def with_method(run, method, **solver):
    """Return ``run`` with another solver method (and solver options)."""
    return replace(run, solver=replace(run.solver, method=method, **solver))


def compare_tables(variant, times=TABLE_TIMES):
    """Return {name: (dtm, rk4)} at ``times`` for xi, psi and chi, and both Results."""
    run, forcing = validation_case(variant)
    dtm = solvers.solve(with_method(run, 'dtm'), forcing, times=times)
    rk4 = solvers.solve(with_method(run, 'rk4', rk4_step=RK4_STEP), forcing, times=times)
    return {name: (dtm.x[:, i], rk4.x[:, i]) for i, name in enumerate(('xi', 'psi', 'chi'))}, \
        dtm, rk4


def format_table(name, t, dtm, rk4):
    """Format one table as the paper prints it (8 decimals)."""
    lines = [f'{name}(t)', f'{"T":>6} {"DTM":>16} {"RK4":>16} {"Error of DTM":>14}']
    for ti, a, b in zip(t, dtm, rk4):
        lines.append(f'{ti:6.2f} {a:16.8f} {b:16.8f} {a - b:14.8f}')
    lines.append(f'max |DTM - RK4| = {np.max(np.abs(dtm - rk4)):.2e}')
    return '\n'.join(lines)
