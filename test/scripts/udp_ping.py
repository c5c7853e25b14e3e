"""Round trips over UDP, for hosts without `ping`: `udp_ping.py serve PORT SECONDS` echoes datagrams for at
most SECONDS; `udp_ping.py ping HOST PORT COUNT INTERVAL` prints one JSON line, the round trips in ms of the
answered ones and the number lost (no answer within 1 s)."""
import json
import socket
import sys
import time


def serve(port, seconds):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("0.0.0.0", port))
        sock.settimeout(0.5)
        print("serving", flush=True)
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                data, peer = sock.recvfrom(2048)
            except socket.timeout:
                continue
            sock.sendto(data, peer)


def ping(host, port, count, interval):
    rtts, lost = [], 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.settimeout(1.0)
        for i in range(count):
            sent = time.monotonic()
            sock.sendto(str(i).encode(), (host, port))
            while True:
                try:
                    data, _ = sock.recvfrom(2048)
                except socket.timeout:
                    lost += 1
                    break
                if data == str(i).encode():
                    rtts.append((time.monotonic() - sent) * 1000)
                    break
            time.sleep(max(0.0, interval - (time.monotonic() - sent)))
    print(json.dumps({"rtt_ms": rtts, "lost": lost}))


if __name__ == "__main__":
    if sys.argv[1] == "serve":
        serve(int(sys.argv[2]), float(sys.argv[3]))
    else:
        ping(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]))
