#!/usr/bin/env python3
"""A topside program that is not a sonarflow graph: it subscribes to a running vehicle over
zenoh and prints the landmarks and poses it publishes.

    sonarflow run graphs/sss_vehicle_topside.toml --host vehicle      # terminal 1
    python3 examples/topside_client.py                                # terminal 2

Needs `pip install eclipse-zenoh cbor2`. Every sample of a sonarflow publisher carries the
message as CBOR in its payload and a CBOR header in its attachment, the array
[kind, type, fingerprint, time_ns, seq] with kind 0 (data), 1 (watermark), 2 (end) or 3
(a batch: the payload is a CBOR sequence of each message's time_ns and then the message).
"""

import argparse
import datetime
import io
import json
import sys
import time

import cbor2
import zenoh

# The header's `kind`.
DATA, WATERMARK, END, BATCH = 0, 1, 2, 3


def messages(kind, payload):
    """The messages of a data sample (one) or of a batch (a CBOR sequence of each message's
    time_ns followed by the message)."""
    if kind == DATA:
        return [cbor2.loads(payload)]
    stream = io.BytesIO(payload)
    decoder = cbor2.CBORDecoder(stream)
    out = []
    while stream.tell() < len(payload):
        _time_ns = decoder.decode()
        out.append(decoder.decode())
    return out


def clock(time_ns):
    """Sensor time (ns since the Unix epoch, UTC) as a time of day."""
    t = datetime.datetime.fromtimestamp(time_ns / 1e9, tz=datetime.timezone.utc)
    return t.strftime("%H:%M:%S.%f")[:-4]


def describe_pose(msg):
    heading = msg.get("heading_deg")
    heading = "?" if heading is None else f"{heading:6.1f}"
    return (
        f"pose       {clock(msg['time'])}  north {msg['north_m']:8.1f} m  "
        f"east {msg['east_m']:8.1f} m  heading {heading} deg"
    )


def describe_landmarks(msg):
    lines = [f"landmarks  {clock(msg['time'])}  {len(msg['landmarks'])} detected"]
    for lm in msg["landmarks"]:
        lines.append(
            f"  #{lm['id']:<4} {lm['class']:<8} north {lm['north_m']:8.1f} m  "
            f"east {lm['east_m']:8.1f} m  height {lm['height_m']:5.2f} m  "
            f"({lm['lat_deg']:.6f}, {lm['lon_deg']:.6f})"
        )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--connect", default="tcp/127.0.0.1:7447", help="the vehicle's endpoint")
    ap.add_argument("--deployment", default="sss-vehicle-topside", help="the graph's name")
    ap.add_argument("--timeout", type=float, default=300.0, help="give up after this, seconds")
    args = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("peer"))
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")

    prefix = f"sonarflow/{args.deployment}"
    counts = {"poses": 0, "landmark_lists": 0, "landmarks": 0, "batches": 0}
    deadline = time.monotonic() + args.timeout
    with zenoh.open(conf) as session:
        # One subscription for everything the vehicle publishes: its links to the topside
        # ({node}/{port}) and the poses.
        sub = session.declare_subscriber(f"{prefix}/**")
        while time.monotonic() < deadline:
            sample = sub.try_recv()
            if sample is None:
                time.sleep(0.005)
                continue
            if sample.attachment is None:
                continue
            kind, type_name, _fingerprint, _time_ns, _seq = cbor2.loads(
                sample.attachment.to_bytes()
            )
            key = str(sample.key_expr)
            if kind == END and key == f"{prefix}/landmarks/landmarks":
                break
            if kind not in (DATA, BATCH):
                continue
            counts["batches"] += kind == BATCH
            for msg in messages(kind, sample.payload.to_bytes()):
                if type_name == "NavState":
                    counts["poses"] += 1
                    print(describe_pose(msg))
                elif type_name == "Landmarks" and key.endswith("/landmarks/landmarks"):
                    counts["landmark_lists"] += 1
                    counts["landmarks"] += len(msg["landmarks"])
                    print(describe_landmarks(msg))
        else:
            print(f"no end of stream within {args.timeout} s", file=sys.stderr)
            print(json.dumps(counts))
            return 1
    print(json.dumps(counts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
