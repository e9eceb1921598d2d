#!/usr/bin/env python3
"""Independent check of can/tether.dbc against the C++ codec.

Parses the DBC (BO_, SG_, SIG_VALTYPE_, data IDs from the CM_ BO_ comments) with a small reader
of its own, decodes every frame printed by can_codec_sample_frames and compares each signal
with the value the C++ decoder produced; recomputes the E2E CRC (CRC-8 SAE J1850 over the data
ID low/high byte and bytes 1..n-1). Exit 1 with one line per mismatch.
usage: dbc_crosscheck.py tether.dbc path/to/can_codec_sample_frames
"""
import re
import struct
import subprocess
import sys


def crc8_j1850(data):
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def parse_dbc(text):
    msgs, floats, data_ids = {}, set(), {}
    cur = None
    for line in text.splitlines():
        m = re.match(r'^BO_ (\d+) (\w+): (\d+) (\w+)', line)
        if m:
            cur = {"name": m.group(2), "dlc": int(m.group(3)), "signals": {}}
            msgs[int(m.group(1))] = cur
            continue
        m = re.match(r'^ SG_ (\w+) : (\d+)\|(\d+)@([01])([+-]) \(([^,]+),([^)]+)\) \[([^|]+)\|([^\]]+)\] "([^"]*)" (.+)$', line)
        if m:
            if cur is None:
                raise SystemExit("SG_ outside BO_: " + line)
            if m.group(4) != "1":
                raise SystemExit("not little-endian: " + line)
            cur["signals"][m.group(1)] = dict(start=int(m.group(2)), length=int(m.group(3)),
                                              signed=m.group(5) == "-", factor=float(m.group(6)),
                                              offset=float(m.group(7)), min=float(m.group(8)),
                                              max=float(m.group(9)))
            continue
        if line.strip() == "":
            cur = None
        m = re.match(r'^SIG_VALTYPE_ (\d+) (\w+) : 1;', line)
        if m:
            floats.add((int(m.group(1)), m.group(2)))
        m = re.match(r'^CM_ BO_ (\d+) ".*data ID 0x([0-9A-Fa-f]{4})', line)
        if m:
            data_ids[int(m.group(1))] = int(m.group(2), 16)
    return msgs, floats, data_ids


def decode_signal(data, can_id, name, s, floats):
    word = int.from_bytes(data.ljust(8, b"\0"), "little")
    raw = (word >> s["start"]) & ((1 << s["length"]) - 1)
    if (can_id, name) in floats:
        return struct.unpack("<f", raw.to_bytes(4, "little"))[0]
    if s["signed"] and raw & (1 << (s["length"] - 1)):
        raw -= 1 << s["length"]
    return raw * s["factor"] + s["offset"]


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    with open(sys.argv[1]) as f:
        text = f.read()
    if not text.startswith("VERSION") or "BU_:" not in text or "NS_ :" not in text:
        print("dbc_crosscheck: missing VERSION/NS_/BU_ section")
        return 1
    msgs, floats, data_ids = parse_dbc(text)
    out = subprocess.run([sys.argv[2]], check=True, capture_output=True, text=True).stdout
    errors, checked = [], 0
    for line in out.splitlines():
        parts = line.split()
        can_id, data = int(parts[0], 16), bytes.fromhex(parts[1])
        if can_id not in msgs:
            errors.append(f"{can_id:03X}: not in the DBC")
            continue
        msg = msgs[can_id]
        if len(data) != msg["dlc"]:
            errors.append(f"{msg['name']}: DLC {len(data)} != DBC {msg['dlc']}")
        for kv in parts[2:]:
            name, value = kv.split("=")
            value = float(value)
            if name not in msg["signals"]:
                errors.append(f"{msg['name']}.{name}: not in the DBC")
                continue
            s = msg["signals"][name]
            got = decode_signal(data, can_id, name, s, floats)
            if abs(got - value) > 1e-9 * max(1.0, abs(value)):
                errors.append(f"{msg['name']}.{name}: DBC decodes {got!r}, C++ decoded {value!r}")
            slack = abs(s["factor"]) + (1e-7 * max(abs(s["min"]), abs(s["max"])) if (can_id, name) in floats else 0)
            if not (s["min"] - slack <= got <= s["max"] + slack):
                errors.append(f"{msg['name']}.{name}: {got!r} outside DBC range")
            checked += 1
        if "E2E_CRC" in msg["signals"]:
            if can_id not in data_ids:
                errors.append(f"{msg['name']}: no data ID in its CM_ BO_ comment")
            else:
                did = data_ids[can_id]
                crc = crc8_j1850(bytes([did & 0xFF, did >> 8]) + data[1:])
                if crc != data[0]:
                    errors.append(f"{msg['name']}: CRC {data[0]:02X}, expected {crc:02X}")
    for e in errors[:50]:
        print("dbc_crosscheck:", e)
    if errors:
        return 1
    if checked == 0:
        print("dbc_crosscheck: no signals checked")
        return 1
    print(f"dbc_crosscheck: {checked} signal values in {len(out.splitlines())} frames agree with the DBC")
    return 0


if __name__ == "__main__":
    sys.exit(main())
