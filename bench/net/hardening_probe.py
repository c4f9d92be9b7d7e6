# Issue 9 probe of the real binaries, loopback only: raw ZMTP 3.0 peers send 10 MiB
# subscriptions, a 5 s subscription flood and 100 000 distinct subscriptions to `serve`, and 1 MiB
# and 10 MiB subscriptions to `relay`; prints serve RSS and heartbeat gaps as a listener sees them.
# Usage: python3 bench/net/hardening_probe.py build/bin/lightstream-server data/hdri/park.exr
import socket, struct, subprocess, time, sys, os, re, threading
BIN = sys.argv[1]; PARK = sys.argv[2]
def rss(pid):
    for l in open(f"/proc/{pid}/status"):
        if l.startswith("VmRSS:"): return int(l.split()[1]) / 1024.0
def free_port():
    s = socket.socket(); s.bind(("127.0.0.1", 0)); p = s.getsockname()[1]; s.close(); return p
def peer(port):
    s = socket.create_connection(("127.0.0.1", port))
    g = bytearray(64); g[0] = 0xFF; g[9] = 0x7F; g[10] = 3; g[12:16] = b"NULL"
    ready = b"\x05READY" + b"\x0bSocket-Type" + struct.pack(">I", 4) + b"XSUB"
    s.sendall(bytes(g) + bytes([4, len(ready)]) + ready)
    s.settimeout(1.0)
    try: s.recv(64 + 28)  # the server's greeting and READY, as a libzmq peer would wait for
    except OSError: pass
    s.settimeout(None)
    return s
def long_frame(s, size):
    try:
        s.sendall(b"\x02" + struct.pack(">Q", size) + b"\x01")
        chunk = b"a" * 65536; left = size - 1
        while left > 0:
            n = min(left, len(chunk)); s.sendall(chunk[:n]); left -= n
        return True
    except OSError:
        return False
def heartbeats(port, seconds):
    # listen-like raw subscriber to hb topic: returns arrival times
    s = peer(port)
    sub = b"\x01ls1/default/hb/"
    s.sendall(bytes([0, len(sub)]) + sub)
    s.settimeout(0.2); times = []; buf = b""; end = time.time() + seconds
    while time.time() < end:
        try:
            d = s.recv(65536)
            if not d: break
            if b"/hb/" in d: times.extend([time.time()] * d.count(b"/hb/"))
        except socket.timeout:
            pass
    s.close(); return times
def gaps(t):
    return max([b - a for a, b in zip(t, t[1:])] or [0])
port = free_port()
srv = subprocess.Popen([BIN, "serve", "--source", "synth:" + PARK, "--bind", f"tcp://127.0.0.1:{port}", "--fps", "21", "--lights", "648"], stderr=open("/tmp/harden_probe_serve.log", "w"))
time.sleep(3)
base = rss(srv.pid)
print(f"serve RSS at start {base:.0f} MB")
# 10 MiB subscription
res = {}
def hbt(): res["t"] = heartbeats(port, 4)
th = threading.Thread(target=hbt); th.start(); time.sleep(0.5)
p = peer(port); ok = long_frame(p, 10 << 20); p.close()
ps = [peer(port) for _ in range(4)]
for q in ps: long_frame(q, 10 << 20)
for q in ps: q.close()
th.join()
print(f"1 + 4 x 10 MiB subscriptions: RSS {rss(srv.pid):.0f} MB (+{rss(srv.pid)-base:.1f}), heartbeats {len(res['t'])} in 4 s, max gap {gaps(res['t'])*1000:.0f} ms")
# 5 s flood of subscriptions
th = threading.Thread(target=lambda: res.__setitem__("t", heartbeats(port, 6))); th.start(); time.sleep(0.5)
f = peer(port); sub = b"\x01ls1/default/info/"; batch = (bytes([0, len(sub)]) + sub) * 5000; n = 0
end = time.time() + 5
f.settimeout(1.0)
while time.time() < end:
    try: f.sendall(batch); n += 5000
    except OSError: break
f.close(); th.join()
print(f"5 s subscription flood ({n} sent): RSS {rss(srv.pid):.0f} MB (+{rss(srv.pid)-base:.1f}), heartbeats {len(res['t'])} in 6 s, max gap {gaps(res['t'])*1000:.0f} ms")
# 100 000 distinct subscriptions
th = threading.Thread(target=lambda: res.__setitem__("t", heartbeats(port, 4))); th.start(); time.sleep(0.5)
f = peer(port); out = b"".join(bytes([0, len(x)]) + x for x in (b"\x01ls1/x%d/" % i for i in range(100000)))
f.sendall(out); time.sleep(2); th.join()
print(f"100000 distinct subscriptions (peer connected): RSS {rss(srv.pid):.0f} MB (+{rss(srv.pid)-base:.1f}), heartbeats {len(res['t'])} in 4 s, max gap {gaps(res['t'])*1000:.0f} ms")
f.close(); time.sleep(1)
print(f"  after the peer left: RSS {rss(srv.pid):.0f} MB (+{rss(srv.pid)-base:.1f})")
# relay 1 MiB / 10 MiB
rport = free_port()
rel = subprocess.Popen([BIN, "relay", "--connect", f"tcp://127.0.0.1:{port}", "--bind", f"tcp://127.0.0.1:{rport}"], stderr=open("/tmp/harden_probe_relay.log", "w"))
time.sleep(1)
for size in (1 << 20, 10 << 20):
    p = peer(rport); long_frame(p, size); time.sleep(0.2); p.close(); time.sleep(0.5)
print(f"relay after 1 MiB + 10 MiB subscriptions: {'alive' if rel.poll() is None else 'exit %s' % rel.returncode}")
t = heartbeats(rport, 2)
print(f"  relay still forwards: {len(t)} heartbeats in 2 s")
rel.terminate(); print("relay exit", rel.wait())
srv.terminate(); print("serve exit", srv.wait())
