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
The default range-of-motion stops (README, "Range of motion"; DESIGN.md section 6).

Prints the stop torque at and beyond each limit, the torque and the rest offset at upright, and
the peak head flexion xi + psi (and the rebound extension) of a 10 ms half-sine at the head COM
with and without the stops.
"""

from headneck_ros import loads, model, params, solvers
import numpy as np
from scipy import optimize


def main():
    m = params.ModelParams()
    p = model.kernel_parameters(m)
    p_free = model.kernel_parameters(params.ModelParams(rom_moment=(0.0, 0.0)))
    for j, joint in enumerate(params.JOINT_NAMES[:2]):
        q, u = np.zeros((3, 3)), np.zeros((3, 3))
        q[:, j] = m.rom_max[j] + np.radians([0.0, 5.0, 10.0])
        # The stop alone: the joint torque less the linear spring's.
        torque = -(model.joint_torques(q, u, p) - model.joint_torques(q, u, p_free))[:, j]
        print(f'{joint}: range [{np.degrees(m.rom_min[j]):.1f}, {np.degrees(m.rom_max[j]):.1f}] '
              f'deg; stop at the flexion limit, +5 deg, +10 deg: '
              + ', '.join(f'{v:.1f}' for v in torque) + ' N m')
    rest = model.joint_torques(np.zeros(3), np.zeros(3), p)[:2]

    # The static equilibrium near upright: joint torques balance gravity, G(q) = tau_joint(q).
    def residual(q2):
        q = np.array([*q2, 0.0])
        return (model.joint_torques(q, np.zeros(3), p) - model.gravity_terms(q, p))[:2]
    rest_q = optimize.fsolve(residual, np.zeros(2), xtol=1e-14)
    print(f'stop torque at upright: neck {rest[0]:.2g}, head {rest[1]:.2g} N m; the rest '
          f'position it gives: xi {rest_q[0]:.2g}, psi {rest_q[1]:.2g} rad')
    run_free = params.from_flat({'model.rom_moment': [0.0, 0.0]})
    for force in (400.0, 1600.0, 3000.0):
        peaks = []
        for run in (params.RunParams(), run_free):
            result = solvers.solve(run, [loads.Impact(force=(force, 0.0))], 1.0, 10000.0)
            theta = np.degrees(result.x[:, 0] + result.x[:, 1])
            peaks.append((theta.max(), theta.min(), result.outcome.name.lower()))
        (f_on, e_on, o_on), (f_off, e_off, o_off) = peaks
        print(f'{force:6.0f} N: peak flexion {f_on:.1f} deg, extension {e_on:.1f} deg ({o_on}); '
              f'without stops {f_off:.1f}, {e_off:.1f} deg ({o_off})')


if __name__ == '__main__':
    main()
