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

"""The linkage as a visualization_msgs/MarkerArray for RViz (frame ``world``)."""

from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray


def linkage_markers(points, stamp_ns):
    """
    Return a MarkerArray of the linkage: a line through ``points`` and a sphere at the last.

    Parameters
    ----------
    points : sequence of (x, z)
        Torso joint, head-neck joint and head COM (headneck_ros.model.linkage_points), m.
    stamp_ns : int
        header.stamp, ns of the simulation clock.

    Returns
    -------
    MarkerArray
        Two markers in namespace ``headneck``.

    """
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    line = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, id=0, ns='headneck')
    line.points = [Point(x=float(x), z=float(z)) for x, z in points]
    line.scale.x = 0.02
    line.color.r, line.color.g, line.color.b, line.color.a = 0.2, 0.6, 1.0, 1.0
    head = points[-1]
    sphere = Marker(type=Marker.SPHERE, action=Marker.ADD, id=1, ns='headneck')
    sphere.pose.position = Point(x=float(head[0]), z=float(head[1]))
    sphere.scale.x = sphere.scale.y = sphere.scale.z = 0.18
    sphere.color.r, sphere.color.g, sphere.color.b, sphere.color.a = 1.0, 0.8, 0.6, 0.9
    for marker in (line, sphere):
        marker.header.frame_id = 'world'
        marker.header.stamp.sec, marker.header.stamp.nanosec = sec, nsec
        marker.pose.orientation.w = 1.0
    return MarkerArray(markers=[line, sphere])
