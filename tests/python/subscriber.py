#!/usr/bin/python3
"""An independent lightstream subscriber: Debian's python3-zmq and python3-protobuf, code
generated from proto/ by protoc, and its own decoding of the packed directions. It receives
whole frames (all layers) and writes what it decoded as JSON, for the C++ side to compare.

usage: subscriber.py PYTHON_PROTO_DIR ENDPOINT STREAM FRAMES OUT.json [TIMEOUT_S]
"""
import json
import math
import struct
import sys
import time

sys.path.insert(0, sys.argv[1])
import zmq  # noqa: E402
from lightstream.v1 import lightstream_pb2 as pb  # noqa: E402

endpoint, stream, want, out_path = sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5]
timeout_s = float(sys.argv[6]) if len(sys.argv) > 6 else 20.0
prefix = "ls1/" + stream + "/"


def oct_decode(u, v):
    """16-bit offset snorm octahedral code -> unit vector (the format of lightstream.proto)."""
    x = (min(u, 65534) - 32767) / 32767.0
    y = (min(v, 65534) - 32767) / 32767.0
    z = 1.0 - abs(x) - abs(y)
    if z < 0.0:
        x, y = ((1.0 - abs(y)) * (-1.0 if x < 0 else 1.0),
                (1.0 - abs(x)) * (-1.0 if y < 0 else 1.0))
    n = math.sqrt(x * x + y * y + z * z)
    return [x / n, y / n, z / n]


ctx = zmq.Context()
sub = ctx.socket(zmq.SUB)
sub.connect(endpoint)
sub.setsockopt_string(zmq.SUBSCRIBE, prefix + "info/")
poller = zmq.Poller()
poller.register(sub, zmq.POLLIN)

info = None
layers = {}   # sequence -> {layer: LightFrame}
frames = []
deadline = time.time() + timeout_s
while len(frames) < want and time.time() < deadline:
    if not poller.poll(100):
        continue
    topic, payload = sub.recv_multipart()
    topic = topic.decode()
    if topic == prefix + "info/":
        if info is None:
            info = pb.StreamInfo()
            info.ParseFromString(payload)
            assert info.schema_major == 1, info.schema_major
            for k in range(len(info.layer_boundaries)):
                sub.setsockopt_string(zmq.SUBSCRIBE, prefix + "layer/%d/" % k)
        continue
    if info is None or not topic.startswith(prefix + "layer/"):
        continue
    f = pb.LightFrame()
    f.ParseFromString(payload)
    assert f.schema_major == 1
    assert topic == prefix + "layer/%d/" % f.layer, (topic, f.layer)
    got = layers.setdefault(f.sequence, {})
    got[f.layer] = f
    if len(got) < f.layer_count or any(s["sequence"] == f.sequence for s in frames):
        continue
    first = got[0]
    stride = 8 if first.encoding == pb.LIGHT_ENCODING_OCT16_CHROMA8_LOGLUM16 else 6
    directions = []
    expected_first = 0
    for k in range(first.layer_count):
        layer = got[k]
        assert layer.first_light == expected_first, (k, layer.first_light, expected_first)
        assert len(layer.lights) == stride * layer.layer_light_count
        for i in range(layer.layer_light_count):
            u, v = struct.unpack_from("<HH", layer.lights, stride * i)
            directions.append(oct_decode(u, v))
        expected_first += layer.layer_light_count
    assert expected_first == first.light_count == info.light_count
    frames.append({"sequence": f.sequence, "light_count": first.light_count,
                   "total_rgb": list(first.total_rgb), "directions": directions,
                   "boundaries": list(info.layer_boundaries)})
    del layers[f.sequence]

with open(out_path, "w") as out:
    json.dump({"frames": frames}, out)
sys.exit(0 if len(frames) >= want else 1)
