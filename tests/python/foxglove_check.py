"""What a Foxglove viewer gets from sonarflow, decoded independently of it.

  foxglove_check.py live URL OUT [--timeout S]   subscribe to every channel of a sink.foxglove
                                                 server until it closes; summary JSON to OUT
  foxglove_check.py stall URL [--timeout S]      subscribe to every channel, then never read
  foxglove_check.py mcap FILE OUT                read a sink.mcap_view file: its Foxglove
                                                 channels (protobuf) and native ones (CBOR)

Messages are decoded with the `foxglove-schemas-protobuf` classes named by each channel's
schema; the client speaks the SDK's `foxglove.sdk.v1` WebSocket subprotocol (the
`foxglove.websocket.v1` messages with inline schemas).
"""

import asyncio
import json
import struct
import sys
import time

import cbor2
import foxglove_schemas_protobuf as fsp  # noqa: F401 (the package holds the modules below)
from foxglove_schemas_protobuf import (
    FrameTransform_pb2,
    GeoJSON_pb2,
    Grid_pb2,
    LocationFix_pb2,
    PointCloud_pb2,
    PoseInFrame_pb2,
    RawImage_pb2,
    SceneUpdate_pb2,
)

CLASSES = {
    "foxglove.RawImage": RawImage_pb2.RawImage,
    "foxglove.Grid": Grid_pb2.Grid,
    "foxglove.LocationFix": LocationFix_pb2.LocationFix,
    "foxglove.PoseInFrame": PoseInFrame_pb2.PoseInFrame,
    "foxglove.FrameTransform": FrameTransform_pb2.FrameTransform,
    "foxglove.SceneUpdate": SceneUpdate_pb2.SceneUpdate,
    "foxglove.GeoJSON": GeoJSON_pb2.GeoJSON,
    "foxglove.PointCloud": PointCloud_pb2.PointCloud,
}


class Summary:
    def __init__(self):
        self.topics = {}
        self.images = {}
        self.scenes = {}
        self.fixes = {}
        self.grids = {}
        self.json = {}
        self.native = {}

    def add(self, topic, schema, encoding, log_time, data):
        t = self.topics.setdefault(topic, {"schema": schema, "encoding": encoding, "count": 0})
        t["count"] += 1
        if encoding == "json":
            self.json.setdefault(topic, []).append(json.loads(data))
            return
        if encoding == "cbor":
            self.add_native(topic, log_time, cbor2.loads(data))
            return
        cls = CLASSES.get(schema)
        if cls is None:
            return
        m = cls()
        m.ParseFromString(data)
        if schema == "foxglove.RawImage":
            self.images.setdefault(topic, []).append(
                {"t": log_time, "width": m.width, "height": m.height, "step": m.step,
                 "encoding": m.encoding, "bytes": len(m.data)})
        elif schema == "foxglove.SceneUpdate":
            self.scenes.setdefault(topic, []).append(
                {"t": log_time,
                 "entities": [{"id": e.id, "class": {kv.key: kv.value for kv in e.metadata}.get("class"),
                               "x": e.spheres[0].pose.position.x if e.spheres else None,
                               "y": e.spheres[0].pose.position.y if e.spheres else None}
                              for e in m.entities]})
        elif schema == "foxglove.LocationFix":
            self.fixes.setdefault(topic, []).append([log_time, m.latitude, m.longitude])
        elif schema == "foxglove.Grid":
            self.grids.setdefault(topic, []).append(
                {"t": log_time, "columns": m.column_count, "rows": len(m.data) // max(m.row_stride, 1),
                 "fields": [f.name for f in m.fields]})

    def add_native(self, topic, log_time, v):
        n = self.native.setdefault(topic, [])
        if "port" in v and "starboard" in v:
            n.append([log_time, len(v["port"]), len(v["starboard"])])
        elif "lat_deg" in v and "lon_deg" in v:
            n.append([log_time, v["lat_deg"], v["lon_deg"]])
        elif "landmarks" in v:
            n.append([log_time, [[lm["id"], lm["class"], lm["east_m"], lm["north_m"]]
                                 for lm in v["landmarks"]]])
        else:
            n.append([log_time])

    def dump(self, path):
        with open(path, "w") as f:
            json.dump({"topics": self.topics, "images": self.images, "scenes": self.scenes,
                       "fixes": self.fixes, "grids": self.grids, "json": self.json,
                       "native": self.native}, f)


async def subscribe_all(ws, deadline):
    """Reads until the advertisement, subscribes to every channel; returns {sub id: channel}."""
    import websockets  # noqa: F401
    channels = {}
    while not channels:
        msg = await asyncio.wait_for(ws.recv(), max(deadline - time.time(), 0.1))
        if isinstance(msg, str):
            m = json.loads(msg)
            if m.get("op") == "advertise":
                for c in m["channels"]:
                    channels[c["id"]] = c
    subs = {}
    for k, (cid, c) in enumerate(sorted(channels.items())):
        subs[k + 1] = c
    await ws.send(json.dumps({"op": "subscribe",
                              "subscriptions": [{"id": k, "channelId": c["id"]} for k, c in subs.items()]}))
    return subs


async def live(url, out, timeout):
    import websockets
    deadline = time.time() + timeout
    s = Summary()
    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        subs = await subscribe_all(ws, deadline)
        try:
            while time.time() < deadline:
                msg = await asyncio.wait_for(ws.recv(), max(deadline - time.time(), 0.1))
                if isinstance(msg, str):
                    m = json.loads(msg)
                    if m.get("op") == "advertise":
                        print("late channels advertised:", [c["topic"] for c in m["channels"]], file=sys.stderr)
                    continue
                if msg[0] != 1:  # 1: message data
                    continue
                sub, log_time = struct.unpack_from("<IQ", msg, 1)
                c = subs.get(sub)
                if c is None:
                    continue
                s.add(c["topic"], c["schemaName"], c["encoding"], log_time, bytes(msg[13:]))
        except websockets.exceptions.ConnectionClosed:
            pass
        except asyncio.TimeoutError:
            print("timed out", file=sys.stderr)
            sys.exit(3)
    s.dump(out)
    print(f"{sum(t['count'] for t in s.topics.values())} messages on {len(s.topics)} channels")


async def stall(url, timeout):
    import websockets
    deadline = time.time() + timeout
    # A small read queue: once 2 messages wait unread, the library stops reading the socket,
    # and the server's queue for this client fills.
    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None,
                                  max_queue=2) as ws:
        await subscribe_all(ws, deadline)
        print("subscribed; not reading", flush=True)
        await asyncio.sleep(max(deadline - time.time(), 0))


def mcap(path, out):
    from mcap.reader import make_reader
    s = Summary()
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            s.add(channel.topic, schema.name if schema else "", channel.message_encoding,
                  message.log_time, message.data)
    s.dump(out)
    print(f"{sum(t['count'] for t in s.topics.values())} messages on {len(s.topics)} channels")


def main():
    args = sys.argv[1:]
    timeout = 300.0
    if "--timeout" in args:
        i = args.index("--timeout")
        timeout = float(args[i + 1])
        del args[i:i + 2]
    if args[:1] == ["live"] and len(args) == 3:
        asyncio.run(live(args[1], args[2], timeout))
    elif args[:1] == ["stall"] and len(args) == 2:
        asyncio.run(stall(args[1], timeout))
    elif args[:1] == ["mcap"] and len(args) == 3:
        mcap(args[1], args[2])
    else:
        print(__doc__, file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
