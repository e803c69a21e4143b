#!/usr/bin/env python3
"""Writes the seed corpora of the scip_stream and mip_stream fuzz targets (tests/fuzz/README.md).

Usage: tests/fuzz/make_device_seeds.py [SHARED_DATA_DIR]   (default ../shared/data of the repo)
The SCIP seeds are built from the shared SCIP 2.0 vectors (spec checksum examples, a real VV of a
URG-04LX-UG01, a real PP of a UTM-30LX-EW) plus scans written as the sensor (and
tests/drivers/fake_urg.h) would send them; the MIP seeds are the packets of the MIP SDK's packet
example (valid and invalid) plus 0x80 sensor packets built as tests/drivers/fake_mip.h does.
Deterministic: no random numbers; the output is committed under tests/fuzz/corpus/.
"""
import math
import os
import re
import struct
import sys

here = os.path.dirname(os.path.abspath(__file__))
shared = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "..", "..", "shared", "data")


def write(target, name, data):
    d = os.path.join(here, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode("latin-1"))


# --- SCIP 2.0 -------------------------------------------------------------------------------
def ck(s):
    return chr((sum(s.encode("latin-1")) & 0x3F) + 0x30)


def enc(v, w):
    return "".join(chr(((v >> (6 * (w - 1 - k))) & 0x3F) + 0x30) for k in range(w))


def status(s):
    return s + ck(s) + "\n"


def simple(echo, st):
    return echo + "\n" + status(st) + "\n"


def params(echo, lines):
    return echo + "\n" + status("00") + "".join(l + "\n" for l in lines) + "\n"


def scan(echo, st, ts, values, w):
    data = "".join(enc(v, w) for v in values)
    out = echo + "\n" + status(st) + enc(ts, 4) + ck(enc(ts, 4)) + "\n"
    for i in range(0, len(data), 64):
        out += data[i:i + 64] + ck(data[i:i + 64]) + "\n"
    return out + "\n"


vec = {}
for line in open(os.path.join(shared, "scip2_test_vectors", "scip2_vectors.txt"), encoding="latin-1"):
    if line.startswith("#") or "\t" not in line:
        continue
    kind, inp = line.rstrip("\n").split("\t")[:2]
    vec.setdefault(kind, []).append(inp)

vv = params("VV", vec["vv_line"])
pp = params("PP", vec["pp_line"])
ii = params("II", ["MODL:UTM-30LX-EW;I"])
write("scip_stream", "spec_stream", vec["stream"][0].replace("\\n", "\n"))
write("scip_stream", "vv_urg04lx", vv)
write("scip_stream", "pp_utm30lx", pp)
write("scip_stream", "param_lines_bad", "VV\n00P\n" + "\n".join(vec["paramline_bad"] + vec["paramline_malformed"]) + "\n\n")
write("scip_stream", "status_lines", "".join(simple(e, s[:2]) for e, s in zip(["QT", "MD0000108001000", "BM"], vec["status"])))
write("scip_stream", "scip20_0E", simple("SCIP2.0", "0E"))
tm = simple("TM0", "00") + "TM1\n" + status("00") + enc(1234, 4) + ck(enc(1234, 4)) + "\n\n" + simple("TM2", "00")
write("scip_stream", "tm_sync", tm)

full = [int(500 + 400 * math.sin(i / 40.0)) for i in range(1081)]
full[3] = 1   # an error code below DMIN
full[9] = 65000  # past DMAX
md_echo = "MD0000108001000"
write("scip_stream", "md_full_utm30lx", scan(md_echo, "99", 0xFFFF00, full, 3))
write("scip_stream", "md_small", scan("MD0100011002000", "99", 77, [20, 23, 24, 60000, 60001, 4095], 3))
write("scip_stream", "md_ack", simple("MD0000108001000", "00") + simple("MD0000108001000", "0E"))
write("scip_stream", "gd_cluster3", scan("GD0000002003", "00", 5, [1000, 2000, 3000, 4000, 5000, 6000, 7000], 3))
write("scip_stream", "ms_2char", scan("MS0000000300101", "99", 9, [100, 200, 300, 4095], 2))
wrap = scan("MD0000000201000", "99", 0xFFFFF0, [100, 200, 300], 3) + scan("MD0000000201000", "99", 0x10, [1, 2, 3], 3)
write("scip_stream", "md_timestamp_wrap", wrap)
s = scan("MD0000000901000", "99", 100, [1000] * 10, 3)
write("scip_stream", "md_bad_checksum", s.replace(enc(1000, 3) * 10 + ck(enc(1000, 3) * 10), enc(1000, 3) * 10 + "!"))
write("scip_stream", "md_short_data", scan("MD0000002001000", "99", 100, [1000] * 10, 3))
session = (simple("QT", "00") + simple("SCIP2.0", "0E") + vv + pp + ii + tm + simple(md_echo, "00") +
           scan(md_echo, "99", 2000, full, 3) + scan(md_echo, "99", 2025, full[::-1], 3))
write("scip_stream", "session_utm30lx", session)
# A sensor still streaming when the host connects: half a scan, then QT.
write("scip_stream", "half_scan_then_qt", scan(md_echo, "99", 3000, full[:200], 3)[1500:] + simple("QT", "00"))
pp_small = params("PP", ["MODL:URG;" + ck("MODL:URG")] + [k + ":" + v + ";" + ck(k + ":" + v) for k, v in
                  [("DMIN", "20"), ("DMAX", "5600"), ("ARES", "1024"), ("AMIN", "44"), ("AMAX", "725"),
                   ("AFRT", "384"), ("SCAN", "600")]])
write("scip_stream", "pp_urg_then_scan", pp_small + scan("MD0044072501000", "99", 1, [i * 8 for i in range(682)], 3))

# --- MIP --------------------------------------------------------------------------------------
def fletcher(b):
    a = c = 0
    for x in b:
        a = (a + x) & 0xFF
        c = (c + a) & 0xFF
    return bytes([a, c])


def packet(dset, fields):
    pay = b"".join(bytes([len(d) + 2, desc]) + d for desc, d in fields)
    head = bytes([0x75, 0x65, dset, len(pay)]) + pay
    return head + fletcher(head)


def f3(v):
    return struct.pack(">fff", *v)


text = open(os.path.join(shared, "mip_sdk_packet_vectors", "packet_example_cpp_check.txt")).read()
seen = []
for hx in re.findall(r"\[(7565[0-9A-F]{8,})\]", text):
    if hx not in seen:
        seen.append(hx)
for i, hx in enumerate(seen):
    write("mip_stream", "sdk_packet_%02d" % i, bytes.fromhex(hx))
write("mip_stream", "sdk_all_packets", b"".join(bytes.fromhex(h) for h in seen))

level = packet(0x80, [(0xD5, struct.pack(">Q", 23067000000)), (0x0E, struct.pack(">I", 1000)),
                      (0x04, f3((0.0, 0.0, -1.0))), (0x05, f3((0.001, -0.002, 0.003))),
                      (0x06, f3((0.21, 0.05, 0.41)))])
tilted = packet(0x80, [(0x04, f3((0.077592, 0.000061, -0.979233))), (0x06, f3((-0.1, 0.25, 0.38)))])
write("mip_stream", "imu_level", level)
write("mip_stream", "imu_tilted", tilted)
write("mip_stream", "imu_mag_only", packet(0x80, [(0x06, f3((0.2, -0.1, 0.4)))]))
write("mip_stream", "imu_accel_not_gravity", packet(0x80, [(0x04, f3((0.5, 0.0, -1.4))), (0x06, f3((0.2, 0, 0.4)))]))
write("mip_stream", "imu_nan_mag", packet(0x80, [(0x04, f3((0, 0, -1))), (0x06, f3((float("nan"), 0, 0.4)))]))
write("mip_stream", "imu_x_vertical", packet(0x80, [(0x04, f3((1.0, 0, 0))), (0x06, f3((0.2, 0.1, 0.4)))]))
write("mip_stream", "imu_gps_time", packet(0x80, [(0x12, struct.pack(">d", 345600.25) + b"\x08\x00\x00\x06"),
                                                  (0x06, f3((0.3, 0.1, 0.2)))]))
write("mip_stream", "imu_wrong_field_size", packet(0x80, [(0x04, b"\x00" * 8)]))
write("mip_stream", "imu_unknown_fields", packet(0x80, [(0x07, b"\x00" * 12), (0x08, b"\x01" * 12),
                                                        (0x06, f3((0.2, 0.1, 0.4)))]))
info = struct.pack(">H", 1108) + b"3DM-GX5-25".ljust(16) + b"6251-4220".ljust(16) + \
       b"6251.12345".ljust(16) + b"I041".ljust(16) + b"5g, 300dps".ljust(16)
write("mip_stream", "device_info", packet(0x01, [(0xF1, b"\x03\x00"), (0x81, info)]))
write("mip_stream", "acks", packet(0x01, [(0xF1, b"\x02\x00")]) + packet(0x0C, [(0xF1, b"\x08\x03")]) +
      packet(0x0C, [(0xF1, b"\x06\x00"), (0x83, b"\x03\xE8")]))
bad = bytearray(level)
bad[-1] ^= 0xFF
write("mip_stream", "stream_resync", b"\x00\x75\x75\x65\x80" + bytes(bad) + level[:7] + b"\x65" + tilted +
      b"\x75\x65\x80\x02\x02\x06" + level + b"\x75")
write("mip_stream", "stream_many", b"".join(level if i % 3 else tilted for i in range(12)))

# --- base link (server/drivers/base/PROTOCOL.md) -------------------------------------------
def frame(payload):
    x = 0
    for c in payload.encode():
        x ^= c
    return "%s*%02X\n" % (payload, x)


write("base_line", "identity", frame("I,1,magnav-ref,1024,1000,420"))
write("base_line", "telemetry_run", "".join(frame("T,%d,%d,%d,%d,0" % (20000 * i, 37 * i, 35 * i, i)) for i in range(8)))
write("base_line", "telemetry_wrap", frame("T,4294960000,2147483600,-2147483600,7,0") + frame("T,12704,-2147483596,2147483596,8,1"))
write("base_line", "battery", frame("B,24150,87") + frame("B,-1,40") + frame("B,12000,-1") + frame("B,-1,-1"))
write("base_line", "errors", "".join(frame("E," + r) for r in ["checksum", "no checksum", "malformed V", "bad seq",
                                                                  "stale seq", "out of range", "unknown", "line too long"]))
write("base_line", "bad_lines", "T,1,2,3,4,0*00\nT,1,2,3\r\n" + frame("T,1,2,3,4")[:-1] + "\r\n" + "X" * 120 + "\n" +
      frame("Q,5") + frame("T,1,x,3,4,0") + "\n\nI,1,n*ZZ\n")
write("base_line", "session", frame("I,1,base,2048,2048,380") + "".join(
    frame("T,%d,%d,%d,%d,%d" % (1000 + 20000 * i, 10 * i, -10 * i, i, 1 if i == 5 else 0)) for i in range(6)) +
    frame("B,23800,-1") + frame("E,stale seq") + frame("T,1200000,60,-60,6,2")[:9])
