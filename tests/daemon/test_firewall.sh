#!/bin/sh
# Network exposure: contactd (live, default udpm URL with ttl=0) in network
# namespace A receives LCM datagrams sent by unicast from namespace B (another
# "host", linked by a veth pair with link-local addresses); with
# scripts/firewall.sh installed in A it receives none of them, while a
# publisher on A itself still gets through.  Nothing leaves the two
# namespaces; every step has a timeout; they are deleted on exit.
# Usage: test_firewall.sh CONTACTD SOURCE_DIR WORK_DIR
set -eu
contactd=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
if ! command -v nft >/dev/null || ! ip netns list >/dev/null 2>&1 || [ "$(id -u)" -ne 0 ]; then
  echo "SKIP: needs root, ip netns and nft"; exit 77
fi
a=cdfwA$$ b=cdfwB$$
cleanup() { ip netns del "$a" 2>/dev/null || true; ip netns del "$b" 2>/dev/null || true; }
trap cleanup EXIT INT TERM
ip netns add "$a"
ip netns add "$b"
ip link add "va$$" netns "$a" type veth peer name "vb$$" netns "$b"
ip -n "$a" addr add 169.254.76.1/30 dev "va$$"
ip -n "$b" addr add 169.254.76.2/30 dev "vb$$"
for ns in "$a" "$b"; do ip -n "$ns" link set lo up; done
ip -n "$a" link set "va$$" up
ip -n "$b" link set "vb$$" up
ip -n "$a" link set lo multicast on
ip -n "$a" route add 224.0.0.0/4 dev lo
cfg="$src/config/lwr4plus.yaml"
url="udpm://239.255.76.67:7667?ttl=0"

# send NS MODE COUNT: LCM datagrams (LC02 short messages on JOINT_STATE with
# a body that is no joint state: counted as received, rejected by fingerprint).
send() {
  ip netns exec "$1" timeout 20 python3 - "$2" "$3" <<'PY'
import socket, struct, sys, time
mode, count = sys.argv[1], int(sys.argv[2])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
if mode == "unicast":
    dest = ("169.254.76.1", 7667)
else:
    s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    dest = ("239.255.76.67", 7667)
for seq in range(count):
    s.sendto(struct.pack(">II", 0x4C433032, seq) + b"JOINT_STATE\0" + b"not a joint state", dest)
    time.sleep(0.002)
PY
}

# run_phase NAME B_UNICAST A_LOCAL: contactd in A while B and A send; prints "received"
run_phase() {
  name=$1
  ip netns exec "$a" timeout -s INT 30 "$contactd" --config "$cfg" --lcm-url "$url" \
    >"$work/$name.out" 2>"$work/$name.err" &
  pid=$!
  i=0
  until grep -q "live on" "$work/$name.err" 2>/dev/null; do
    i=$((i + 1)); [ $i -le 200 ] || { echo "FAIL $name: contactd did not start"; cat "$work/$name.err"; exit 1; }
    sleep 0.1
  done
  [ "$2" -eq 0 ] || send "$b" unicast "$2"
  [ "$3" -eq 0 ] || send "$a" multicast "$3"
  sleep 0.5
  kill -INT $pid
  wait $pid || { echo "FAIL $name: contactd exited with $?"; cat "$work/$name.err"; exit 1; }
  sed -n 's/.*stopped: \([0-9]*\) received.*/\1/p' "$work/$name.err"
}

open=$(run_phase open 50 0)
echo "without the rule: $open of 50 datagrams from the other host received"
[ "$open" -eq 50 ] || { echo "FAIL: expected the other host's 50 datagrams to arrive without the rule"; exit 1; }

ip netns exec "$a" bash "$src/scripts/firewall.sh" install
closed=$(run_phase closed 50 30)
echo "with the rule: $closed received (50 from the other host, 30 from this host sent)"
dropped=$(ip netns exec "$a" nft list table inet contactd | sed -n 's/.*counter packets \([0-9]*\) .*drop.*/\1/p')
echo "the rule's drop counter: $dropped"
[ "$closed" -eq 30 ] || { echo "FAIL: expected exactly this host's 30 datagrams"; exit 1; }
[ "$dropped" -eq 50 ] || { echo "FAIL: expected 50 dropped"; exit 1; }
ip netns exec "$a" bash "$src/scripts/firewall.sh" remove
echo "ok: the rule keeps other hosts' datagrams out and lets this host's in"
