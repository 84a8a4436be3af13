"""ROS 2 message definitions as text (the ``ros2msg`` schema format MCAP files carry).

Each definition is written out field by field as in the ROS 2 Humble interface packages
(``builtin_interfaces``, ``std_msgs``, ``geometry_msgs``, ``sensor_msgs``, ``nav_msgs``,
``tf2_msgs``), with every nested type spelled with its package. :func:`msgdef_text` gives a
type's full schema: its own fields, then each dependency (depth first, each once) after a
separator line of 80 ``=`` and ``MSG: pkg/Type``, the layout ``ros2 bag record`` writes and
Foxglove, ``rosbags`` and ``mcap-ros2-support`` read.
"""

from __future__ import annotations

__all__ = ["MSGDEFS", "FOXGLOVE_MSGDEFS", "msgdef_text", "dependencies", "full_name"]

#: Field lists keyed by ``pkg/Type`` (without the ``msg/`` part).
MSGDEFS: dict[str, str] = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id",
    "std_msgs/Float64": "float64 data",
    "std_msgs/String": "string data",
    "std_msgs/MultiArrayDimension": "string label\nuint32 size\nuint32 stride",
    "std_msgs/MultiArrayLayout": "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset",
    "std_msgs/Float64MultiArray": "std_msgs/MultiArrayLayout layout\nfloat64[] data",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Point32": "float32 x\nfloat32 y\nfloat32 z",
    "geometry_msgs/Polygon": "geometry_msgs/Point32[] points",
    "geometry_msgs/PolygonStamped": "std_msgs/Header header\ngeometry_msgs/Polygon polygon",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1",
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation",
    "geometry_msgs/PoseStamped": "std_msgs/Header header\ngeometry_msgs/Pose pose",
    "geometry_msgs/PoseWithCovariance": "geometry_msgs/Pose pose\nfloat64[36] covariance",
    "geometry_msgs/Twist": "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular",
    "geometry_msgs/TwistWithCovariance": "geometry_msgs/Twist twist\nfloat64[36] covariance",
    "geometry_msgs/Transform": (
        "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation"
    ),
    "geometry_msgs/TransformStamped": (
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform"
    ),
    "tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms",
    "nav_msgs/MapMetaData": (
        "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\n"
        "geometry_msgs/Pose origin"
    ),
    "nav_msgs/OccupancyGrid": "std_msgs/Header header\nnav_msgs/MapMetaData info\nint8[] data",
    "nav_msgs/Odometry": (
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
        "geometry_msgs/TwistWithCovariance twist"
    ),
    "nav_msgs/Path": "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses",
    "sensor_msgs/LaserScan": (
        "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n"
        "float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\n"
        "float32[] ranges\nfloat32[] intensities"
    ),
}

_SEP = "=" * 80


#: Foxglove's ROS 2 schemas (package ``foxglove_msgs``, the field order of Foxglove's schema
#: reference), for what ROS has no type for: the 3D scene and grids. Kept apart from
#: :data:`MSGDEFS` (which mirrors ROS 2 Humble's own packages).
FOXGLOVE_MSGDEFS: dict[str, str] = {
    "builtin_interfaces/Duration": "int32 sec\nuint32 nanosec",
    "foxglove_msgs/Color": "float64 r\nfloat64 g\nfloat64 b\nfloat64 a",
    "foxglove_msgs/Vector2": "float64 x\nfloat64 y",
    "foxglove_msgs/KeyValuePair": "string key\nstring value",
    "foxglove_msgs/ArrowPrimitive": (
        "geometry_msgs/Pose pose\nfloat64 shaft_length\nfloat64 shaft_diameter\nfloat64 head_length\n"
        "float64 head_diameter\nfoxglove_msgs/Color color"
    ),
    "foxglove_msgs/CubePrimitive": "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\nfoxglove_msgs/Color color",
    "foxglove_msgs/SpherePrimitive": "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\nfoxglove_msgs/Color color",
    "foxglove_msgs/CylinderPrimitive": (
        "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\nfloat64 bottom_scale\nfloat64 top_scale\n"
        "foxglove_msgs/Color color"
    ),
    "foxglove_msgs/LinePrimitive": (
        "uint8 type\ngeometry_msgs/Pose pose\nfloat64 thickness\nbool scale_invariant\n"
        "geometry_msgs/Point[] points\nfoxglove_msgs/Color color\nfoxglove_msgs/Color[] colors\nuint32[] indices"
    ),
    "foxglove_msgs/TriangleListPrimitive": (
        "geometry_msgs/Pose pose\ngeometry_msgs/Point[] points\nfoxglove_msgs/Color color\n"
        "foxglove_msgs/Color[] colors\nuint32[] indices"
    ),
    "foxglove_msgs/TextPrimitive": (
        "geometry_msgs/Pose pose\nbool billboard\nfloat64 font_size\nbool scale_invariant\n"
        "foxglove_msgs/Color color\nstring text"
    ),
    "foxglove_msgs/ModelPrimitive": (
        "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nfoxglove_msgs/Color color\nbool override_color\n"
        "string url\nstring media_type\nuint8[] data"
    ),
    "foxglove_msgs/SceneEntityDeletion": "builtin_interfaces/Time timestamp\nuint8 type\nstring id",
    "foxglove_msgs/SceneEntity": (
        "builtin_interfaces/Time timestamp\nstring frame_id\nstring id\nbuiltin_interfaces/Duration lifetime\n"
        "bool frame_locked\nfoxglove_msgs/KeyValuePair[] metadata\nfoxglove_msgs/ArrowPrimitive[] arrows\n"
        "foxglove_msgs/CubePrimitive[] cubes\nfoxglove_msgs/SpherePrimitive[] spheres\n"
        "foxglove_msgs/CylinderPrimitive[] cylinders\nfoxglove_msgs/LinePrimitive[] lines\n"
        "foxglove_msgs/TriangleListPrimitive[] triangles\nfoxglove_msgs/TextPrimitive[] texts\n"
        "foxglove_msgs/ModelPrimitive[] models"
    ),
    "foxglove_msgs/SceneUpdate": (
        "foxglove_msgs/SceneEntityDeletion[] deletions\nfoxglove_msgs/SceneEntity[] entities"
    ),
    "foxglove_msgs/PackedElementField": "string name\nuint32 offset\nuint8 type",
    "foxglove_msgs/Grid": (
        "builtin_interfaces/Time timestamp\nstring frame_id\ngeometry_msgs/Pose pose\nuint32 column_count\n"
        "foxglove_msgs/Vector2 cell_size\nuint32 row_stride\nuint32 cell_stride\n"
        "foxglove_msgs/PackedElementField[] fields\nuint8[] data"
    ),
}

_ALL: dict[str, str] = {**MSGDEFS, **FOXGLOVE_MSGDEFS}


def _short(name: str) -> str:
    parts = name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return f"{parts[0]}/{parts[2]}"
    return name


def full_name(name: str) -> str:
    """The ``pkg/msg/Type`` form ros2 bag uses as a schema name.

    >>> full_name("nav_msgs/Odometry")
    'nav_msgs/msg/Odometry'
    """
    pkg, typ = _short(name).split("/")
    return f"{pkg}/msg/{typ}"


def dependencies(name: str) -> list[str]:
    """Nested message types of ``name``, depth first, each once (``name`` itself excluded).

    >>> dependencies("geometry_msgs/PoseStamped")
    ['std_msgs/Header', 'builtin_interfaces/Time', 'geometry_msgs/Pose', \
'geometry_msgs/Point', 'geometry_msgs/Quaternion']
    """
    out: list[str] = []

    def walk(n: str) -> None:
        for line in _ALL[n].splitlines():
            typ = line.split()[0].split("[")[0]
            if "/" in typ and typ not in out and typ != _short(name):
                out.append(typ)
                walk(typ)

    walk(_short(name))
    return out


def msgdef_text(name: str) -> str:
    """The concatenated ROS 2 message definition of ``name`` (``pkg/Type`` or ``pkg/msg/Type``).

    >>> print(msgdef_text("std_msgs/Header"))
    builtin_interfaces/Time stamp
    string frame_id
    ================================================================================
    MSG: builtin_interfaces/Time
    int32 sec
    uint32 nanosec
    """
    short = _short(name)
    if short not in _ALL:
        raise KeyError(f"no ROS 2 message definition for {name!r}")
    parts = [_ALL[short]]
    for dep in dependencies(short):
        parts.append(f"{_SEP}\nMSG: {dep}\n{_ALL[dep]}")
    return "\n".join(parts)
