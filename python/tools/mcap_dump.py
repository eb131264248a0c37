#!/usr/bin/env python3
"""Dump a balbot MCAP recording with the standard `mcap` reader (no balbot
code): one CSV line per message, `topic,log_time_ns,seq,alpha_or_tau1,tau2`,
then `# topic count` lines. A file cut short (a recorder killed with
kill -9) is read record by record up to where it ends, and says so.

    python3 python/tools/mcap_dump.py run.mcap
"""
import json
import sys

from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader


def main(path: str) -> int:
    channels = {}
    counts = {}
    truncated = False
    with open(path, "rb") as f:
        reader = StreamReader(f, skip_magic=False, emit_chunks=False)
        try:
            for record in reader.records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message):
                    topic = channels[record.channel_id]
                    counts[topic] = counts.get(topic, 0) + 1
                    m = json.loads(record.data)
                    if topic == "/state":
                        print(f"{topic},{record.log_time},{m['seq']},{m['q'][5]!r},")
                    elif topic == "/torque":
                        print(f"{topic},{record.log_time},{m['seq']},{m['tau_nm'][0]!r},{m['tau_nm'][1]!r}")
        except Exception as e:  # the end of a file cut short
            truncated = True
            print(f"# truncated: {type(e).__name__}: {e}")
    for topic, n in sorted(counts.items()):
        print(f"# {topic} {n}")
    print(f"# complete {not truncated}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
