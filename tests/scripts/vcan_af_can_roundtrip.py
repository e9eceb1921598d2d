"""Label vcan. A raw AF_CAN socket binds to vcan0, and a frame written by one socket is read back,
identifier and payload intact, by another with a matching filter; binding to a missing
interface fails with an OSError instead of hanging."""
import errno
import socket
import struct
import sys

FRAME = struct.Struct("=IB3x8s")  # struct can_frame: can_id, len, pad, data[8]


def fail(msg):
    print("FAIL: " + msg, file=sys.stderr)
    sys.exit(1)


try:
    tx = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    rx = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
except OSError as e:
    fail(f"cannot create an AF_CAN socket: {e} (kernel without CAN? use scripts/vcan-tests.sh)")
rx.setsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FILTER, struct.pack("=II", 0x321, socket.CAN_SFF_MASK))
rx.settimeout(5.0)
for s in (tx, rx):
    try:
        s.bind(("vcan0",))
    except OSError as e:
        fail(f"bind to vcan0 failed: {e}")

payload = bytes([0x00, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0xFF])
tx.send(FRAME.pack(0x300, 2, b"\x01\x02"))  # filtered out by rx
tx.send(FRAME.pack(0x321, 8, payload))
try:
    can_id, length, data = FRAME.unpack(rx.recv(FRAME.size))
except socket.timeout:
    fail("no frame received within 5 s")
if (can_id, length, data) != (0x321, 8, payload):
    fail(f"received id=0x{can_id:X} len={length} data={data.hex()}, sent id=0x321 len=8 data={payload.hex()}")

bad = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
try:
    bad.bind(("vcan9",))
    fail("bind to the missing interface vcan9 succeeded")
except OSError as e:
    if e.errno != errno.ENODEV:
        fail(f"bind to vcan9 failed with {e}, expected ENODEV")
print("OK: AF_CAN round trip on vcan0, filter honoured, missing interface -> ENODEV")
