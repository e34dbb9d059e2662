"""Reads a sonarflow MCAP recording with the `mcap` package and prints a JSON summary:
channels with their message counts and schema names, and the first message of a channel
decoded from CBOR."""
import json
import sys

import cbor2
from mcap.reader import make_reader

path, topic = sys.argv[1], sys.argv[2]
counts, types, first = {}, {}, None
with open(path, "rb") as f:
    reader = make_reader(f)
    for schema, channel, message in reader.iter_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        types[channel.topic] = [schema.name if schema else None, channel.message_encoding]
        if channel.topic == topic and first is None:
            first = {"log_time": message.log_time, "value": cbor2.loads(message.data)}
print(json.dumps({"counts": counts, "types": types, "first": first}))
