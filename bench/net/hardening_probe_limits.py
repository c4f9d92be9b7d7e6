# Issue 9 probe, the other rows: a fake server sends `listen` a 300 MiB message (RSS and what
# was accepted), and 1100 one-byte connections to `serve` under `ulimit -n 1024` (time until a new
# `listen` gets its first frame). Loopback only.
# Usage: python3 bench/net/hardening_probe_limits.py build/bin/lightstream-server data/hdri/park.exr
import socket, struct, subprocess, time, sys, resource
BIN=sys.argv[1]; PARK=sys.argv[2]
def rss(pid, key="VmRSS:"):
    for l in open(f"/proc/{pid}/status"):
        if l.startswith(key): return int(l.split()[1])/1024.0
# 1) a fake server sends listen a 300 MiB message
ls=socket.socket(); ls.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1); ls.bind(("127.0.0.1",0)); ls.listen(1); port=ls.getsockname()[1]
lst=subprocess.Popen([BIN,"listen","--connect",f"tcp://127.0.0.1:{port}","--timeout","6"],stderr=open("/tmp/harden_p3_listen.log","w"),stdout=subprocess.DEVNULL)
c,_=ls.accept()
g=bytearray(64); g[0]=0xFF; g[9]=0x7F; g[10]=3; g[12:16]=b"NULL"; g[32]=1
ready=b"\x05READY"+b"\x0bSocket-Type"+struct.pack(">I",4)+b"XPUB"
c.sendall(bytes(g)+bytes([4,len(ready)])+ready)
time.sleep(0.5)
base=rss(lst.pid)
topic=b"ls1/default/layer/0/"
sent=0
try:
    c.sendall(bytes([1,len(topic)])+topic)
    c.sendall(b"\x02"+struct.pack(">Q",300<<20))
    chunk=b"x"*(1<<20)
    for i in range(300): c.sendall(chunk); sent+=1
except OSError: pass
time.sleep(0.5)
print(f"300 MiB message to listen: {sent} MiB accepted before the cut, listen RSS {rss(lst.pid):.0f} MB (peak {rss(lst.pid,'VmHWM:'):.0f} MB, +{rss(lst.pid,'VmHWM:')-base:.0f} MB over start)")
c.close(); lst.wait(); ls.close()
print("  listen:", open("/tmp/harden_p3_listen.log").read().strip().splitlines()[-1][:200])
# 2) 1100 one-byte connections to a server with 1024 fds
s=socket.socket(); s.bind(("127.0.0.1",0)); port=s.getsockname()[1]; s.close()
srv=subprocess.Popen(["bash","-c",f"ulimit -n 1024; exec {BIN} serve --source synth:{PARK} --bind tcp://127.0.0.1:{port} --fps 21 --lights 72"],stderr=open("/tmp/harden_p3_serve.log","w"))
time.sleep(3)
resource.setrlimit(resource.RLIMIT_NOFILE,(4096,4096))
conns=[]
for i in range(1100):
    try:
        x=socket.create_connection(("127.0.0.1",port),timeout=1); x.sendall(b"\xff"); conns.append(x)
    except OSError: break
t0=time.time()
r=subprocess.run([BIN,"listen","--connect",f"tcp://127.0.0.1:{port}","--frames","1","--timeout","40","-q"],capture_output=True,text=True)
print(f"{len(conns)} one-byte connections open: a new listen got its first frame after {time.time()-t0:.1f} s (rc {r.returncode})")
for x in conns: x.close()
srv.terminate(); srv.wait()
print("  serve log:", [l for l in open('/tmp/harden_p3_serve.log').read().splitlines() if 'limit' in l or 'descriptors' in l])
