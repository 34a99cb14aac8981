#!/usr/bin/env python3
"""Independent RIHS01 (REP 2011) type-hash calculator for the ROS 2 interfaces cdpr speaks.

Standard library only (json, hashlib). The field definitions below are hand-copied from
the ROS 2 Jazzy `.msg`/`.srv` files (ros2/common_interfaces@jazzy 5283bd97,
ros2/rcl_interfaces@jazzy 003987ec, ros2/geometry2@jazzy 646342c6) and fed through a
re-implementation of `rosidl_generator_type_description` (ros2/rosidl@jazzy 1d92ce39,
rosidl_generator_type_description/__init__.py):

* each interface becomes an IndividualTypeDescription
  `{"type_name": "pkg/msg/Name", "fields": [{"name", "type": {"type_id", "capacity",
  "string_capacity", "nested_type_name"}}]}` (default values are dropped before hashing,
  constants are never part of it);
* the full description is `{"type_description": <top>, "referenced_type_descriptions":
  [<every transitively referenced type, sorted by type_name>]}`;
* it is dumped with `json.dumps(..., separators=(', ', ': '), sort_keys=False,
  ensure_ascii=True)` and the SHA-256 hex digest is prefixed with `RIHS01_`.

`.msg` -> IDL conventions that matter for the hash (rosidl_adapter/msg/__init__.py):
`char` -> uint8, `byte` -> octet (FIELD_TYPE_BYTE), `float32` -> float, `float64` -> double,
`bool` -> boolean; a message without fields gets `uint8 structure_needs_at_least_one_member`;
a service `Foo` gets types `Foo` (fields request_message, response_message, event_message),
`Foo_Request`, `Foo_Response` and `Foo_Event` (info: service_msgs/msg/ServiceEventInfo,
request: sequence<Foo_Request, 1>, response: sequence<Foo_Response, 1>).

Usage:  python3 tests/ros2/rihs01.py            # print all hashes, check the published ones
        python3 tests/ros2/rihs01.py --json T   # print the hashed JSON text of type T
Exit status is 1 if any computed hash differs from a published value listed in PUBLISHED.
"""

import hashlib
import json
import sys

# type_description_interfaces/msg/FieldType.msg
BASE_TYPE_ID = {
    'nested': 1,
    'int8': 2, 'uint8': 3, 'int16': 4, 'uint16': 5,
    'int32': 6, 'uint32': 7, 'int64': 8, 'uint64': 9,
    'float32': 10, 'float64': 11,  # FIELD_TYPE_FLOAT / FIELD_TYPE_DOUBLE
    'char': 3,                     # .msg char is IDL uint8
    'bool': 15, 'byte': 16,
    'string': 17, 'wstring': 18,
    'bounded_string': 21, 'bounded_wstring': 22,
}
ARRAY_OFFSET = 48            # FIELD_TYPE_*_ARRAY             e.g. DOUBLE_ARRAY = 59
BOUNDED_SEQUENCE_OFFSET = 96  # FIELD_TYPE_*_BOUNDED_SEQUENCE  e.g. NESTED_TYPE_BOUNDED_SEQUENCE = 97
UNBOUNDED_SEQUENCE_OFFSET = 144  # FIELD_TYPE_*_UNBOUNDED_SEQUENCE e.g. DOUBLE_UNBOUNDED_SEQUENCE = 155

PRIMITIVES = {'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64',
              'float32', 'float64', 'char', 'bool', 'byte', 'string', 'wstring'}

# Field lists in .msg syntax (comments and constants stripped), ROS 2 Jazzy.
# Nested types without a package are resolved against the defining package, as rosidl does.
MSGS = {
    'builtin_interfaces/msg/Time': ['int32 sec', 'uint32 nanosec'],
    'builtin_interfaces/msg/Duration': ['int32 sec', 'uint32 nanosec'],
    'std_msgs/msg/String': ['string data'],
    'std_msgs/msg/Header': ['builtin_interfaces/Time stamp', 'string frame_id'],
    'std_msgs/msg/ColorRGBA': ['float32 r', 'float32 g', 'float32 b', 'float32 a'],
    'std_msgs/msg/MultiArrayDimension': ['string label', 'uint32 size', 'uint32 stride'],
    'std_msgs/msg/MultiArrayLayout': ['MultiArrayDimension[] dim', 'uint32 data_offset'],
    'std_msgs/msg/Float64MultiArray': ['MultiArrayLayout layout', 'float64[] data'],
    'geometry_msgs/msg/Vector3': ['float64 x', 'float64 y', 'float64 z'],
    'geometry_msgs/msg/Vector3Stamped': ['std_msgs/Header header', 'Vector3 vector'],
    'geometry_msgs/msg/Twist': ['Vector3 linear', 'Vector3 angular'],
    'geometry_msgs/msg/TwistStamped': ['std_msgs/Header header', 'Twist twist'],
    'geometry_msgs/msg/Point': ['float64 x', 'float64 y', 'float64 z'],
    'geometry_msgs/msg/Quaternion': ['float64 x', 'float64 y', 'float64 z', 'float64 w'],
    'geometry_msgs/msg/Pose': ['Point position', 'Quaternion orientation'],
    'geometry_msgs/msg/Transform': ['Vector3 translation', 'Quaternion rotation'],
    'geometry_msgs/msg/TransformStamped': [
        'std_msgs/Header header', 'string child_frame_id', 'Transform transform'],
    'sensor_msgs/msg/JointState': [
        'std_msgs/Header header', 'string[] name', 'float64[] position',
        'float64[] velocity', 'float64[] effort'],
    'sensor_msgs/msg/CompressedImage': [
        'std_msgs/Header header', 'string format', 'uint8[] data'],
    'tf2_msgs/msg/TFMessage': ['geometry_msgs/TransformStamped[] transforms'],
    'visualization_msgs/msg/UVCoordinate': ['float32 u', 'float32 v'],
    'visualization_msgs/msg/MeshFile': ['string filename', 'uint8[] data'],
    'visualization_msgs/msg/Marker': [
        'std_msgs/Header header', 'string ns', 'int32 id', 'int32 type', 'int32 action',
        'geometry_msgs/Pose pose', 'geometry_msgs/Vector3 scale', 'std_msgs/ColorRGBA color',
        'builtin_interfaces/Duration lifetime', 'bool frame_locked',
        'geometry_msgs/Point[] points', 'std_msgs/ColorRGBA[] colors',
        'string texture_resource', 'sensor_msgs/CompressedImage texture',
        'UVCoordinate[] uv_coordinates', 'string text', 'string mesh_resource',
        'MeshFile mesh_file', 'bool mesh_use_embedded_materials'],
    'visualization_msgs/msg/MarkerArray': ['Marker[] markers'],
    'diagnostic_msgs/msg/KeyValue': ['string key', 'string value'],
    'diagnostic_msgs/msg/DiagnosticStatus': [
        'byte level', 'string name', 'string message', 'string hardware_id',
        'KeyValue[] values'],
    'diagnostic_msgs/msg/DiagnosticArray': [
        'std_msgs/Header header', 'DiagnosticStatus[] status'],
    'service_msgs/msg/ServiceEventInfo': [
        'uint8 event_type', 'builtin_interfaces/Time stamp', 'char[16] client_gid',
        'int64 sequence_number'],
}

SRVS = {
    'std_srvs/srv/Trigger': ([], ['bool success', 'string message']),
    # Not used by cdpr; here because rmw_zenoh's docs/design.md publishes its hash.
    'example_interfaces/srv/AddTwoInts': (['int64 a', 'int64 b'], ['int64 sum']),
}


def _add_service(name, request, response):
    MSGS[name + '_Request'] = request or ['uint8 structure_needs_at_least_one_member']
    MSGS[name + '_Response'] = response or ['uint8 structure_needs_at_least_one_member']
    MSGS[name + '_Event'] = [
        'service_msgs/ServiceEventInfo info',
        name + '_Request[<=1] request',
        name + '_Response[<=1] response',
    ]
    MSGS[name] = [
        name + '_Request request_message',
        name + '_Response response_message',
        name + '_Event event_message',
    ]


for _name, (_req, _resp) in SRVS.items():
    _add_service(_name, _req, _resp)


def _resolve(type_name, owner):
    """Turn a .msg nested type reference into a full 'pkg/msg/Name' (or 'pkg/srv/Name_X')."""
    if type_name.count('/') == 2:
        return type_name
    package = owner.split('/')[0]
    if '/' in type_name:
        package, type_name = type_name.split('/')
    return f'{package}/msg/{type_name}'


def parse_field(spec, owner):
    """Parse one '.msg' field line, e.g. 'float64[] data', 'char[16] client_gid'."""
    ftype, name = spec.split()
    capacity = 0
    offset = 0
    if ftype.endswith(']'):
        ftype, bracket = ftype[:-1].split('[')
        if bracket == '':
            offset = UNBOUNDED_SEQUENCE_OFFSET
        elif bracket.startswith('<='):
            offset = BOUNDED_SEQUENCE_OFFSET
            capacity = int(bracket[2:])
        else:
            offset = ARRAY_OFFSET
            capacity = int(bracket)
    string_capacity = 0
    if ftype.startswith('string<=') or ftype.startswith('wstring<='):
        base, bound = ftype.split('<=')
        string_capacity = int(bound)
        ftype = 'bounded_' + base
    nested = ''
    if ftype in PRIMITIVES or ftype.startswith('bounded_'):
        type_id = BASE_TYPE_ID[ftype]
    else:
        type_id = BASE_TYPE_ID['nested']
        nested = _resolve(ftype, owner)
    return {
        'name': name,
        'type': {
            'type_id': type_id + offset,
            'capacity': capacity,
            'string_capacity': string_capacity,
            'nested_type_name': nested,
        },
    }


def individual(type_name):
    return {
        'type_name': type_name,
        'fields': [parse_field(f, type_name) for f in MSGS[type_name]],
    }


def full_description(type_name):
    top = individual(type_name)
    seen = set()
    queue = [f['type']['nested_type_name'] for f in top['fields']
             if f['type']['nested_type_name']]
    while queue:
        t = queue.pop()
        if t in seen:
            continue
        seen.add(t)
        queue.extend(f['type']['nested_type_name'] for f in individual(t)['fields']
                     if f['type']['nested_type_name'])
    return {
        'type_description': top,
        'referenced_type_descriptions': [individual(t) for t in sorted(seen)],
    }


def hashable_json(type_name):
    return json.dumps(full_description(type_name), skipkeys=False, ensure_ascii=True,
                      check_circular=True, allow_nan=False, indent=None,
                      separators=(', ', ': '), sort_keys=False)


def rihs01(type_name):
    return 'RIHS01_' + hashlib.sha256(hashable_json(type_name).encode('utf-8')).hexdigest()


# Values published by real rosidl output; the hashes above are computed, these are copied.
# Sources (see docs/ros2-wire-notes.md):
#   D = ros2/rmw_zenoh docs/design.md @2feea92b (rmw_zenoh key-expression examples)
#   H = rosidl_generator_c output `*__description.c` (`..._get_type_hash`) vendored in
#       hpmicro/hpm_sdk @375f7cbc middleware/microros/kilted/include/<pkg>/<pkg>/{msg,srv}/detail/
#   A = rosidl_generator_c output `*__struct.h` (`..._TYPE_HASH`) in
#       micro-ROS/micro_ros_arduino @57e9c210 (iron/rolling, 2023-03) src/<pkg>/{msg,srv}/detail/
# Both H (Kilted) and A (Iron-era) agree, and the Jazzy .msg/.srv files give the same hashes,
# so these are the Jazzy values too.
PUBLISHED = {
    'builtin_interfaces/msg/Time': (
        'RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197', 'H+A'),
    'builtin_interfaces/msg/Duration': (
        'RIHS01_e8d009f659816f758b75334ee1a9ca5b5c0b859843261f14c7f937349599d93b', 'H+A'),
    'std_msgs/msg/Header': (
        'RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01', 'H+A'),
    'std_msgs/msg/String': (
        'RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18', 'D+H+A'),
    'std_msgs/msg/Float64MultiArray': (
        'RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f', 'H+A'),
    'geometry_msgs/msg/Vector3': (
        'RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d', 'H+A'),
    'geometry_msgs/msg/Vector3Stamped': (
        'RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a', 'H+A'),
    'geometry_msgs/msg/Twist': (
        'RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a', 'H+A'),
    'geometry_msgs/msg/TwistStamped': (
        'RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64', 'H+A'),
    'geometry_msgs/msg/TransformStamped': (
        'RIHS01_0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206', 'H+A'),
    'sensor_msgs/msg/JointState': (
        'RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e', 'H+A'),
    'tf2_msgs/msg/TFMessage': (
        'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087', 'A'),
    'visualization_msgs/msg/Marker': (
        'RIHS01_45b13ccf791f225962bf74e746f9644518855d783a6f42ba0cc14fde2b4f3ce0', 'H+A'),
    'visualization_msgs/msg/MarkerArray': (
        'RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf', 'H+A'),
    'diagnostic_msgs/msg/DiagnosticArray': (
        'RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e', 'H+A'),
    'std_srvs/srv/Trigger': (
        'RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f', 'H+A'),
    'std_srvs/srv/Trigger_Request': (
        'RIHS01_d010825374ce8918e72bfd826c82603e60f45419e932ea976f807b74a863a199', 'H+A'),
    'std_srvs/srv/Trigger_Response': (
        'RIHS01_2d946c21e2fc3f1e9ca6986a8191d85fcc70097a8bb7771a053564bc47009cdf', 'H+A'),
    'std_srvs/srv/Trigger_Event': (
        'RIHS01_ec4a1d26b0575e61906890342aba9523a2360e9845857c5590fa6e23bc39e1c2', 'H+A'),
    'example_interfaces/srv/AddTwoInts': (
        'RIHS01_e118de6bf5eeb66a2491b5bda11202e7b68f198d6f67922cf30364858239c81a', 'D+H'),
}

TYPES = [
    'builtin_interfaces/msg/Time',
    'builtin_interfaces/msg/Duration',
    'std_msgs/msg/Header',
    'std_msgs/msg/String',
    'std_msgs/msg/Float64MultiArray',
    'geometry_msgs/msg/Vector3',
    'geometry_msgs/msg/Vector3Stamped',
    'geometry_msgs/msg/Twist',
    'geometry_msgs/msg/TwistStamped',
    'geometry_msgs/msg/TransformStamped',
    'sensor_msgs/msg/JointState',
    'tf2_msgs/msg/TFMessage',
    'visualization_msgs/msg/Marker',
    'visualization_msgs/msg/MarkerArray',
    'diagnostic_msgs/msg/DiagnosticArray',
    'std_srvs/srv/Trigger',
    'std_srvs/srv/Trigger_Request',
    'std_srvs/srv/Trigger_Response',
    'std_srvs/srv/Trigger_Event',
    'example_interfaces/srv/AddTwoInts',
]


def dds_type_name(type_name):
    """rmw_zenoh's key-expression type name, e.g. std_msgs::msg::dds_::String_.

    For a service rmw_zenoh strips 'Response_' from the response type's name, so the key
    uses e.g. std_srvs::srv::dds_::Trigger_ together with the service type's own hash."""
    package, kind, name = type_name.split('/')
    return f'{package}::{kind}::dds_::{name}_'


def main(argv):
    if len(argv) == 3 and argv[1] == '--json':
        print(hashable_json(argv[2]))
        return 0
    failures = 0
    for t in TYPES:
        h = rihs01(t)
        note = ''
        if t in PUBLISHED:
            published, source = PUBLISHED[t]
            ok = published == h
            failures += not ok
            note = f'  [= published, {source}]' if ok else f'  [MISMATCH, published {published}]'
        else:
            note = '  [no published value]'
        print(f'{t:40s} {dds_type_name(t):48s} {h}{note}')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
