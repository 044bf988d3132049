#!/usr/bin/env bash
# Restrict contactd's LCM input port to this host with nftables.
#
# LCM's udpm provider binds 0.0.0.0 on its port: ttl=0 keeps what contactd
# *sends* on this host, but any host that can reach this one can *send* to
# the port (unicast works as well as multicast).  This rule drops every UDP
# datagram to the port whose source address is not one of this host's own
# (multicast looped back from local publishers has a local source address).
# It does not stop a forged source address on the local network segment:
# for a network you do not trust, also set input.auth_key_file (HMAC-SHA256,
# see README "Security").
#
#   sudo scripts/firewall.sh install [--port 7667]   # add (or replace) the rule
#   sudo scripts/firewall.sh status                   # show it with its drop counter
#   sudo scripts/firewall.sh remove                   # delete it
#   scripts/firewall.sh print [--port 7667]           # the ruleset, for /etc/nftables.conf
#
# The rule lives in its own table (inet contactd); install is idempotent.
# Rules added with nft do not survive a reboot: add the output of `print`
# to /etc/nftables.conf (Debian's nftables service loads it at boot).
set -euo pipefail

usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//' >&2; exit 2; }

cmd=${1:-}
[ -n "$cmd" ] || usage
shift
port=7667
while [ $# -gt 0 ]; do
  case "$1" in
    --port) port=${2:-}; shift 2 ;;
    --port=*) port=${1#--port=}; shift ;;
    *) echo "firewall.sh: unknown argument '$1'" >&2; usage ;;
  esac
done
case "$port" in
  ''|*[!0-9]*) echo "firewall.sh: --port must be a number, got '$port'" >&2; exit 2 ;;
esac
if [ "$port" -lt 1 ] || [ "$port" -gt 65535 ]; then
  echo "firewall.sh: --port must be in [1, 65535], got $port" >&2; exit 2
fi

ruleset() {
  cat <<RULES
table inet contactd {
  chain input {
    type filter hook input priority -10; policy accept;
    udp dport $port fib saddr type local accept comment "contactd: LCM from this host"
    udp dport $port counter drop comment "contactd: LCM from other hosts"
  }
}
RULES
}

need_nft() {
  command -v nft >/dev/null || { echo "firewall.sh: nft not found (apt-get install nftables)" >&2; exit 1; }
}

case "$cmd" in
  print) ruleset ;;
  install)
    need_nft
    # Create-then-delete makes the replacement atomic and idempotent.
    { echo "table inet contactd"; echo "delete table inet contactd"; ruleset; } | nft -f -
    echo "firewall.sh: UDP port $port accepts datagrams from this host only (table inet contactd)"
    ;;
  remove)
    need_nft
    if nft list table inet contactd >/dev/null 2>&1; then
      nft delete table inet contactd
      echo "firewall.sh: table inet contactd removed"
    else
      echo "firewall.sh: no table inet contactd (nothing to remove)"
    fi
    ;;
  status)
    need_nft
    if nft list table inet contactd 2>/dev/null; then exit 0; fi
    echo "firewall.sh: not installed (no table inet contactd)"; exit 1
    ;;
  *) echo "firewall.sh: unknown command '$cmd'" >&2; usage ;;
esac
