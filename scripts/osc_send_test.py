#!/usr/bin/env python3
"""Plays an NTU RGB+D .skeleton file as KinectV2-OSC: one UDP datagram per joint,
/bodies/{bodyId}/joints/{JointType} with f x, f y, f z (m) and s trackingState, then the two
/bodies/{bodyId}/hands/{Left|Right} messages, at 30 Hz.

An independent check of anatomirror's OSC receiver: the standard library only, with an OSC 1.0
encoder written here by hand (no liblo), so the receiver is not only tested against its own
encoder. Usage:

    scripts/osc_send_test.py FILE.skeleton [--host 127.0.0.1] [--port 12345] [--fps 30]

Prints the frames and datagrams sent. Exit 1 with a message naming the file and line on a bad
file.
"""
import argparse
import socket
import struct
import sys
import time

JOINTS = [
    "SpineBase", "SpineMid", "Neck", "Head", "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight", "HipLeft", "KneeLeft", "AnkleLeft",
    "FootLeft", "HipRight", "KneeRight", "AnkleRight", "FootRight", "SpineShoulder", "HandTipLeft",
    "ThumbLeft", "HandTipRight", "ThumbRight",
]
STATES = {0: "NotTracked", 1: "Inferred", 2: "Tracked"}


def osc_string(s):
    """An OSC string: ASCII, NUL-terminated, padded with NULs to a multiple of 4 bytes."""
    b = s.encode("ascii") + b"\0"
    return b + b"\0" * (-len(b) % 4)


def osc_message(address, *args):
    """An OSC 1.0 message of float and string arguments, big-endian."""
    tags = ","
    payload = b""
    for a in args:
        if isinstance(a, float):
            tags += "f"
            payload += struct.pack(">f", a)
        elif isinstance(a, str):
            tags += "s"
            payload += osc_string(a)
        else:
            raise TypeError("unsupported OSC argument %r" % (a,))
    return osc_string(address) + osc_string(tags) + payload


class BadFile(Exception):
    pass


def read_ntu(path):
    """Frames of (body id, [(x, y, z, state)] * 25) from an NTU .skeleton file."""
    with open(path, "r", encoding="ascii", errors="replace") as f:
        lines = [(n + 1, l.split()) for n, l in enumerate(f)]
    lines = [(n, l) for n, l in lines if l]
    pos = 0

    def take(count=None):
        nonlocal pos
        if pos >= len(lines):
            raise BadFile("%s: ends early (line %d)" % (path, lines[-1][0] if lines else 0))
        n, fields = lines[pos]
        pos += 1
        if count is not None and len(fields) < count:
            raise BadFile("%s:%d: %d values, expected %d" % (path, n, len(fields), count))
        return n, fields

    try:
        _, head = take(1)
        frames = []
        for _ in range(int(head[0])):
            _, b = take(1)
            bodies = []
            for _ in range(int(b[0])):
                _, info = take(10)
                _, jc = take(1)
                if int(jc[0]) != 25:
                    raise BadFile("%s: %s joints, expected 25" % (path, jc[0]))
                joints = []
                for _ in range(25):
                    _, j = take(12)
                    joints.append((float(j[0]), float(j[1]), float(j[2]), STATES.get(int(j[11]), "NotTracked")))
                bodies.append((int(info[0]), joints))
            frames.append(bodies)
        return frames
    except ValueError as e:
        raise BadFile("%s:%d: %s" % (path, lines[pos - 1][0], e))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("file")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=12345)
    p.add_argument("--fps", type=float, default=30.0)
    a = p.parse_args()
    try:
        frames = read_ntu(a.file)
    except (OSError, BadFile) as e:
        print("osc_send_test: error: %s" % e, file=sys.stderr)
        return 1
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent = 0
    start = time.monotonic()
    for i, bodies in enumerate(frames):
        delay = start + i / a.fps - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        for body_id, joints in bodies:
            for name, (x, y, z, state) in zip(JOINTS, joints):
                sock.sendto(osc_message("/bodies/%d/joints/%s" % (body_id, name), x, y, z, state), (a.host, a.port))
                sent += 1
            for hand in ("Left", "Right"):
                sock.sendto(osc_message("/bodies/%d/hands/%s" % (body_id, hand), "Unknown", "Low"), (a.host, a.port))
                sent += 1
    print("sent %d frames (%d datagrams) of %s to %s:%d in %.2f s"
          % (len(frames), sent, a.file, a.host, a.port, time.monotonic() - start))
    return 0


if __name__ == "__main__":
    sys.exit(main())
