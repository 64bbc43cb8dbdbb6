#!/usr/bin/env python3
"""A serial device on a pseudo-terminal, for the tests of gyrocal record: it prints the slave's
path on its first line of standard output, then writes the lines of LINES_FILE to the master
(line i at i * DELAY_S seconds), and closes the master, as an unplugged device would.

    serial_device.py LINES_FILE [DELAY_S] [--wait-for-key] [--hold-s S]

--wait-for-key: the lines from the first that starts with a digit or a sign wait until the host
sends a byte (as a sketch that waits for a key does). --hold-s: keep the port open this long
after the last line before closing it.
"""
import os
import pty
import select
import sys
import termios
import time
import tty


def wait_for_host(slave, limit_s=120.0):
    """Returns once the host has opened and set up the port: gyrocal sets VMIN to 0 and then
    discards what waited in the port, so a line written before that would be lost, as it is
    from a real device that starts before the host (a loaded machine can take seconds)."""
    end = time.monotonic() + limit_s
    def vmin():
        v = termios.tcgetattr(slave)[6][termios.VMIN]
        return v if isinstance(v, int) else ord(v)

    while vmin() != 0 and time.monotonic() < end:
        time.sleep(0.02)
    time.sleep(0.3)  # the host's flush follows its setup


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    wait_for_key = "--wait-for-key" in sys.argv
    hold_s = 0.5
    if "--hold-s" in sys.argv:
        hold_s = float(sys.argv[sys.argv.index("--hold-s") + 1])
        args = [a for a in args if a != sys.argv[sys.argv.index("--hold-s") + 1]]
    lines = open(args[0], "rb").read().splitlines(keepends=True)
    delay = float(args[1]) if len(args) > 1 else 0.0005
    master, slave = pty.openpty()
    tty.setraw(slave)
    print(os.ttyname(slave), flush=True)
    wait_for_host(slave)
    waited = not wait_for_key
    start = time.monotonic()
    for i, line in enumerate(lines):
        if not waited and line[:1] in b"0123456789-+":
            while not select.select([master], [], [], 10)[0]:
                pass
            os.read(master, 64)
            waited = True
            start = time.monotonic() - i * delay
        os.write(master, line)
        # on schedule: line i at i * DELAY_S, written in bursts where the sleeps would be too short
        ahead = start + (i + 1) * delay - time.monotonic()
        if ahead > 0.002:
            time.sleep(ahead)
    time.sleep(hold_s)
    os.close(master)
    time.sleep(0.3)
    os.close(slave)


if __name__ == "__main__":
    main()
