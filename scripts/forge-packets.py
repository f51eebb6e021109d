#!/usr/bin/env python3
"""An attacker on the cell's network without the key: sends RTP packets shaped like the pose
stream (version 2, payload type 96, a made-up SSRC, increasing sequence numbers, ~400 bytes of
random 'ciphertext' and an 80-bit 'authentication tag') to the gateway's pose port, at a fixed
rate, for the remote demo (scripts/remote-demo.sh). poselinksrc must drop and count every one.

  forge-packets.py HOST PORT --rate 100 --seconds 20
Prints how many it sent."""
import argparse
import os
import socket
import struct
import time

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("host")
ap.add_argument("port", type=int)
ap.add_argument("--rate", type=float, default=100, help="packets per second")
ap.add_argument("--seconds", type=float, default=10)
a = ap.parse_args()

s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
ssrc = struct.unpack("!I", os.urandom(4))[0]
seq = struct.unpack("!H", os.urandom(2))[0]
sent = 0
start = time.monotonic()
while time.monotonic() - start < a.seconds:
    header = struct.pack("!BBHII", 0x80, 96, seq & 0xFFFF, (sent * 1800) & 0xFFFFFFFF, ssrc)
    s.sendto(header + os.urandom(400 + 10), (a.host, a.port))
    sent += 1
    seq += 1
    time.sleep(max(0.0, start + sent / a.rate - time.monotonic()))
print(f"forge-packets: {sent} forged packets sent to {a.host}:{a.port}")
