"""The smallest Python plant that keeps balbot's contract: a loopback device.

It reports a robot at rest on a stand (upright, wheels still) and "applies"
every torque by handing it straight back as the torque delivered, clamped to
the drive's peak. Around that, everything a plant owes: a fixed-rate clock
that never waits on the controller, the deadline, DEADLINE_MISSED, the
watchdog and safe mode, SATURATED, skipped ticks after an overrun, refusing
to be a second plant on one robot, and a FINAL state on SIGTERM. Replace
``read_state`` and ``apply_torque`` with your device's I/O.

    PYTHONPATH=python python3 python/examples/loopback_plant.py --rate 1000
    balbot check-plant -- python3 python/examples/loopback_plant.py

The robot instance comes from ``--instance``, else ``BALBOT_INSTANCE``.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import balbot_wire as bw  # noqa: E402


def read_state():
    """Your encoders and IMU, in SI units: q, eta, alpha_dot (docs/wire.md)."""
    return [0.0] * 6, [0.0, 0.0], 0.0


def apply_torque(tau_nm):
    """Your drives' setpoints [N m]; returns what they deliver."""
    return tau_nm


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--instance", default=os.environ.get("BALBOT_INSTANCE", bw.DEFAULT_INSTANCE))
    p.add_argument("--rate", type=float, default=1000.0, help="tick rate [Hz]")
    p.add_argument("--duration", type=float, default=0.0, help="run length [s]; 0: until SIGINT/SIGTERM")
    p.add_argument("--deadline-frac", type=float, default=0.5, help="answer deadline as a share of the period")
    p.add_argument("--peak-torque", type=float, default=0.38, help="the drives' peak torque [N m]")
    p.add_argument("--watchdog-periods", type=int, default=3)
    p.add_argument("--resume-after", type=int, default=3)
    p.add_argument("--startup-timeout", type=float, default=10.0, help="wait this long for a controller [s]")
    a = p.parse_args()
    if not (a.rate > 0 and a.duration >= 0 and 0 < a.deadline_frac <= 1 and a.peak_torque > 0):
        p.error("--rate, --peak-torque must be > 0, --duration >= 0, --deadline-frac in (0, 1]")
    return a


def main() -> int:
    args = parse_args()
    stop = bw.StopFlag()
    try:
        ports = bw.PlantPorts(args.instance, role="python-loopback")
    except bw.UnsafeRoot as e:
        print(f"loopback_plant: error: {e}", file=sys.stderr)
        return bw.SETUP_EXIT
    except bw.SecondPlant as e:
        print(f"loopback_plant: error: {e}", file=sys.stderr)
        return bw.SLOT_HELD_EXIT
    waited = bw.monotonic_ns()
    while not ports.controller_connected():
        if stop.requested:
            return 0
        if bw.monotonic_ns() - waited > args.startup_timeout * 1e9:
            print(f"loopback_plant: error: no controller on `{args.instance}` within {args.startup_timeout} s", file=sys.stderr)
            return 2
        bw.sleep_until_ns(bw.monotonic_ns() + 1_000_000)

    period = int(round(1e9 / args.rate))
    deadline_offset = int(period * args.deadline_frac)
    final = int(args.duration * args.rate) if args.duration > 0 else None
    watchdog = bw.Watchdog(args.watchdog_periods, args.resume_after)
    held, held_seq = (0.0, 0.0), bw.NO_COMMAND
    applied_seq, delivered = bw.NO_COMMAND, (0.0, 0.0)
    next_flags = 0
    start = bw.monotonic_ns() + period
    seq = 0
    while True:
        if stop.requested and (final is None or seq < final):
            final = seq
        scheduled = start + seq * period
        bw.sleep_until_ns(scheduled)
        late = (bw.monotonic_ns() - scheduled) // period
        if late >= 1:
            # Overrun: skip to the latest tick boundary instead of bursting.
            skip = late if final is None else min(late, final - seq)
            if skip > 0:
                seq += skip
                scheduled = start + seq * period
                next_flags |= bw.StateFlags.SKIPPED

        q, eta, alpha_dot = read_state()
        flags = next_flags | (bw.StateFlags.FINAL if seq == final else 0)
        next_flags = 0
        publish_ns = bw.monotonic_ns()
        ports.publish(
            bw.StateSample(
                seq=seq,
                plant_time_ns=seq * period,
                publish_time_ns=publish_ns,
                q=(bw.ctypes.c_double * 6)(*q),
                eta=(bw.ctypes.c_double * 2)(*eta),
                alpha_dot=alpha_dot,
                period_ns=period,
                applied_seq=applied_seq,
                delivered_tau_nm=(bw.ctypes.c_double * 2)(*delivered),
                flags=int(flags),
                drive_status=0,
            )
        )

        answer = bw.wait_for_answer(ports, seq, scheduled + deadline_offset)
        valid = False
        if answer is None:
            next_flags |= bw.StateFlags.DEADLINE_MISSED
        else:
            cmd, receive_ns = answer
            verdict, tau, clamped = bw.judge(cmd, receive_ns, args.peak_torque)
            if verdict == "apply":
                held, held_seq, valid = tau, cmd.seq, True
                if clamped:
                    next_flags |= bw.StateFlags.SATURATED
        if watchdog.tick(valid):
            next_flags |= bw.StateFlags.SAFE_MODE
            command, command_seq = (0.0, 0.0), bw.NO_COMMAND
        else:
            command, command_seq = held, held_seq
        delivered, applied_seq = apply_torque(command), command_seq

        if seq == final:
            break
        seq += 1
    apply_torque((0.0, 0.0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
