"""
Foxglove's schemas as ROS 2 messages: ``foxglove_msgs/msg/FrameTransforms``, ``SceneUpdate``.

With every foxglove_msgs type they use; the others are ROS's (geometry_msgs,
builtin_interfaces). Generated from the npm package ``@foxglove/schemas`` 2.1.0 (MIT, Foxglove
Technologies), comments left out::

    const s = require('@foxglove/schemas/internal');
    s.generateRosMsg(s.generateRosMsgDefinition(s.foxgloveMessageSchemas[NAME],
                                                {rosVersion: 2}), {rosVersion: 2});

for ``FrameTransforms``, ``SceneUpdate`` and the schemas they nest that have no ROS
equivalent. Foxglove's 3D panel knows these by name.
"""

__all__ = ['MSGS']

#: ``pkg/msg/Name`` -> its .msg text
MSGS: dict[str, str] = {
    'foxglove_msgs/msg/FrameTransforms': (
        'foxglove_msgs/FrameTransform[] transforms\n'),
    'foxglove_msgs/msg/FrameTransform': (
        'builtin_interfaces/Time timestamp\n'
        'string parent_frame_id\n'
        'string child_frame_id\n'
        'geometry_msgs/Vector3 translation\n'
        'geometry_msgs/Quaternion rotation\n'),
    'foxglove_msgs/msg/SceneUpdate': (
        'foxglove_msgs/SceneEntityDeletion[] deletions\n'
        'foxglove_msgs/SceneEntity[] entities\n'),
    'foxglove_msgs/msg/SceneEntityDeletion': (
        'builtin_interfaces/Time timestamp\n'
        'uint8 MATCHING_ID=0\n'
        'uint8 ALL=1\n'
        'uint8 type\n'
        'string id\n'),
    'foxglove_msgs/msg/SceneEntity': (
        'builtin_interfaces/Time timestamp\n'
        'string frame_id\n'
        'string id\n'
        'builtin_interfaces/Duration lifetime\n'
        'bool frame_locked\n'
        'foxglove_msgs/KeyValuePair[] metadata\n'
        'foxglove_msgs/ArrowPrimitive[] arrows\n'
        'foxglove_msgs/CubePrimitive[] cubes\n'
        'foxglove_msgs/SpherePrimitive[] spheres\n'
        'foxglove_msgs/CylinderPrimitive[] cylinders\n'
        'foxglove_msgs/LinePrimitive[] lines\n'
        'foxglove_msgs/TriangleListPrimitive[] triangles\n'
        'foxglove_msgs/TextPrimitive[] texts\n'
        'foxglove_msgs/ModelPrimitive[] models\n'),
    'foxglove_msgs/msg/KeyValuePair': (
        'string key\n'
        'string value\n'),
    'foxglove_msgs/msg/ArrowPrimitive': (
        'geometry_msgs/Pose pose\n'
        'float64 shaft_length\n'
        'float64 shaft_diameter\n'
        'float64 head_length\n'
        'float64 head_diameter\n'
        'foxglove_msgs/Color color\n'),
    'foxglove_msgs/msg/Color': (
        'float64 r\n'
        'float64 g\n'
        'float64 b\n'
        'float64 a\n'),
    'foxglove_msgs/msg/CubePrimitive': (
        'geometry_msgs/Pose pose\n'
        'geometry_msgs/Vector3 size\n'
        'foxglove_msgs/Color color\n'),
    'foxglove_msgs/msg/SpherePrimitive': (
        'geometry_msgs/Pose pose\n'
        'geometry_msgs/Vector3 size\n'
        'foxglove_msgs/Color color\n'),
    'foxglove_msgs/msg/CylinderPrimitive': (
        'geometry_msgs/Pose pose\n'
        'geometry_msgs/Vector3 size\n'
        'float64 bottom_scale\n'
        'float64 top_scale\n'
        'foxglove_msgs/Color color\n'),
    'foxglove_msgs/msg/LinePrimitive': (
        'uint8 LINE_STRIP=0\n'
        'uint8 LINE_LOOP=1\n'
        'uint8 LINE_LIST=2\n'
        'uint8 type\n'
        'geometry_msgs/Pose pose\n'
        'float64 thickness\n'
        'bool scale_invariant\n'
        'geometry_msgs/Point[] points\n'
        'foxglove_msgs/Color color\n'
        'foxglove_msgs/Color[] colors\n'
        'uint32[] indices\n'),
    'foxglove_msgs/msg/TriangleListPrimitive': (
        'geometry_msgs/Pose pose\n'
        'geometry_msgs/Point[] points\n'
        'foxglove_msgs/Color color\n'
        'foxglove_msgs/Color[] colors\n'
        'uint32[] indices\n'),
    'foxglove_msgs/msg/TextPrimitive': (
        'geometry_msgs/Pose pose\n'
        'bool billboard\n'
        'float64 font_size\n'
        'bool scale_invariant\n'
        'foxglove_msgs/Color color\n'
        'string text\n'),
    'foxglove_msgs/msg/ModelPrimitive': (
        'geometry_msgs/Pose pose\n'
        'geometry_msgs/Vector3 scale\n'
        'foxglove_msgs/Color color\n'
        'bool override_color\n'
        'string url\n'
        'string media_type\n'
        'uint8[] data\n'),
}
