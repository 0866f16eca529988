#!/usr/bin/env python3
"""Issue 22's check of the OSC receiver: each NTU skeleton file is sent as KinectV2-OSC at 30 Hz
(one datagram per joint) to `anatomirror track osc://127.0.0.1:PORT --idle-timeout 2`, by
`anatomirror send --schema kinectv2` and by scripts/osc_send_test.py (an independent encoder),
and compared with `anatomirror track FILE` on the file itself: the fraction of the file's frames
with a body that arrived, and the median distance of the tracked joints (all bodies, all joints)
between matched frames. Both sides are tracked --online, and also the receiver's side with track's
default (offline) against the file --online, the issue's wording.

    scripts/osc_check.py BUILD/anatomirror ../shared/data/ntu_skeleton/*.skeleton
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def tracked(path):
    with open(path) as f:
        t = json.load(f)
    return [(fr["timestamp_us"], {b["id"]: b["positions"] for b in fr["bodies"]}) for fr in t["frames"]]


def compare(file, ref, got):
    """Fraction of the file's frames with a body that arrived in got, and the distances (mm) of
    the joints of the bodies both tracked outputs hold in matched frames."""
    sys.path.insert(0, HERE)
    import osc_send_test
    frames = osc_send_test.read_ntu(file)
    with_body = [i for i, bodies in enumerate(frames) if bodies]
    if not with_body or not got:
        return 0.0, []
    # The receiver stamps arrival times: match on time since the first frame sent, within half a frame.
    # Re-anchored at each match, so a late sender drifts without losing the alignment.
    t0r, t0g = ref[with_body[0]][0], got[0][0]
    dists, arrived, j = [], 0, 0
    for i in with_body:
        tr, bodies = ref[i]
        while j + 1 < len(got) and abs(got[j + 1][0] - t0g - (tr - t0r)) <= abs(got[j][0] - t0g - (tr - t0r)):
            j += 1
        if abs(got[j][0] - t0g - (tr - t0r)) > 16667:
            continue
        t0r, t0g = tr, got[j][0]
        arrived += 1
        for bid, pos in bodies.items():
            if bid not in got[j][1]:
                continue
            for a, b in zip(pos, got[j][1][bid]):
                dists.append(1000.0 * sum((x - y) ** 2 for x, y in zip(a, b)) ** 0.5)
    return arrived / len(with_body), dists


def run_osc(binary, file, sender, port, extra, out):
    track = subprocess.Popen([binary, "track", "osc://127.0.0.1:%d" % port, "--idle-timeout", "2", "-q",
                              "--out", out, "--report", out + ".report.json"] + extra,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(0.3)  # the receiver binds
    if sender == "send":
        cmd = [binary, "send", file, "--to", "osc://127.0.0.1:%d" % port, "--schema", "kinectv2", "-q"]
    else:
        cmd = [sys.executable, os.path.join(HERE, "osc_send_test.py"), file, "--port", str(port)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    log = track.communicate()[0]
    if track.returncode != 0:
        raise RuntimeError("track failed: " + log)


def main():
    binary, files = sys.argv[1], sys.argv[2:]
    tmp = tempfile.mkdtemp(prefix="osc_check_")
    port = 39000 + os.getpid() % 1000
    rows = []
    for file in files:
        ref = os.path.join(tmp, "ref.json")
        subprocess.run([binary, "track", file, "--online", "-q", "--out", ref, "--report", ref + ".r.json"],
                       check=True, stdout=subprocess.DEVNULL)
        reference = tracked(ref)
        for sender in ("send", "python"):
            for mode, extra in (("online", ["--online"]), ("offline", [])):
                out = os.path.join(tmp, "osc.json")
                run_osc(binary, file, sender, port, extra, out)
                frac, d = compare(file, reference, tracked(out))
                rows.append((os.path.basename(file), sender, mode, frac, statistics.median(d) if d else float("nan"),
                             max(d) if d else float("nan")))
                print("%-32s %-7s %-8s arrived %6.2f %%  median %7.3f mm  max %8.3f mm" % (rows[-1][0], sender, mode,
                      100 * frac, rows[-1][4], rows[-1][5]), flush=True)
    for sender in ("send", "python"):
        for mode in ("online", "offline"):
            sel = [r for r in rows if r[1] == sender and r[2] == mode]
            print("ALL %-7s %-8s arrived min %6.2f %%  median of medians %7.3f mm  worst median %7.3f mm"
                  % (sender, mode, 100 * min(r[3] for r in sel), statistics.median(r[4] for r in sel),
                     max(r[4] for r in sel)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
