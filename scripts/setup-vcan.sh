#!/usr/bin/env bash
# Create virtual CAN interfaces (default vcan0 and vcan1) and bring them up, where the kernel allows.
#
#   scripts/setup-vcan.sh [IFACE...]
#
# Idempotent: interfaces that already exist as vcan and are up are left alone. Loads the vcan
# module (modprobe vcan) if the kernel does not know the device type yet. Where that cannot work
# it says why and exits non-zero:
#   3  the kernel has no CAN / no vcan driver (e.g. CONFIG_CAN not set: "Unknown device type",
#      socket(AF_CAN) -> EAFNOSUPPORT; on Ubuntu the module is in linux-modules-extra-$(uname -r))
#   4  not permitted: creating or raising an interface needs root (CAP_NET_ADMIN)
#   1  anything else (an interface of that name that is not vcan, ip missing, ...)
#   2  bad usage
# and points at the alternatives: scripts/vcan-vm.sh (real vcan in a small VM) and the project's
# AF_UNIX bus (bus name unix:NAME).
set -uo pipefail
PROG=setup-vcan.sh

hint() {
  cat >&2 <<'EOF'
setup-vcan.sh: alternatives on this host:
  - real vcan0/vcan1 inside a small qemu VM:  scripts/vcan-vm.sh -- CMD ARGS...
    (scripts/vcan-tests.sh BUILD_DIR JUNIT_XML runs the ctest label vcan there automatically)
  - no kernel CAN at all: the project's AF_UNIX datagram bus, bus name unix:NAME (e.g. unix:rig)
    instead of vcan0, same struct can_frame bytes, every node sees every frame
EOF
}

ifaces=("$@")
[[ ${#ifaces[@]} -gt 0 ]] || ifaces=(vcan0 vcan1)
for i in "${ifaces[@]}"; do
  if [[ $i == -h || $i == --help ]]; then sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
  if ! [[ $i =~ ^[A-Za-z0-9_.-]{1,15}$ ]]; then
    echo "$PROG: '$i' is not a valid interface name (1-15 characters of A-Z a-z 0-9 _ . -)" >&2
    exit 2
  fi
done

if ! command -v ip >/dev/null 2>&1; then
  echo "$PROG: the 'ip' command is missing: apt-get install iproute2" >&2
  exit 1
fi

is_root() { [[ $EUID -eq 0 ]]; }

# AF_CAN probe, independent of ip: "ok", "EAFNOSUPPORT" or "unknown" (no python3).
af_can_probe() {
  local py
  for py in /usr/bin/python3 python3; do
    if command -v "$py" >/dev/null 2>&1; then
      "$py" -c '
import errno, socket
try:
    socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
    print("ok")
except OSError as e:
    print(errno.errorcode.get(e.errno, str(e.errno)))' 2>/dev/null && return 0
    fi
  done
  echo unknown
}

link_kind() {  # prints "vcan" or "other"; fails if $1 does not exist (one process, no pipes)
  local out
  out=$(ip -details link show dev "$1" 2>/dev/null) || return 1
  if [[ $out =~ $'\n'[[:space:]]+vcan([[:space:]]|$) ]]; then echo vcan; else echo other; fi
}

is_up() {  # IFF_UP in the interface flags
  local flags
  read -r flags < "/sys/class/net/$1/flags" 2>/dev/null || return 1
  (( flags & 1 ))
}

no_can() {  # $1 = what ip said
  local kernel af modinfo
  kernel=$(uname -r)
  af=$(af_can_probe)
  modinfo="modprobe vcan: $2"
  echo "$PROG: cannot create virtual CAN interfaces: this kernel ($kernel) has no vcan driver." >&2
  echo "$PROG:   ip link add ... type vcan says: $1" >&2
  case $af in
    EAFNOSUPPORT) echo "$PROG:   socket(AF_CAN, SOCK_RAW, CAN_RAW) fails with EAFNOSUPPORT: the kernel has no CAN support at all (CONFIG_CAN not set)" >&2 ;;
    ok) echo "$PROG:   AF_CAN sockets work, only the vcan module is missing (Ubuntu: apt-get install linux-modules-extra-$kernel)" >&2 ;;
    *) echo "$PROG:   AF_CAN probe: $af" >&2 ;;
  esac
  echo "$PROG:   $modinfo" >&2
  hint
  exit 3
}

need_root() {  # $1 = what needs doing
  echo "$PROG: $1 needs root (CAP_NET_ADMIN); run: sudo scripts/setup-vcan.sh ${ifaces[*]}" >&2
  local af
  af=$(af_can_probe)
  if [[ $af == EAFNOSUPPORT ]]; then
    echo "$PROG: besides, this kernel ($(uname -r)) has no CAN support at all: socket(AF_CAN) fails with EAFNOSUPPORT, so root would not help here" >&2
    hint
    exit 3
  fi
  hint
  exit 4
}

tried_modprobe=""
for ifc in "${ifaces[@]}"; do
  if kind=$(link_kind "$ifc"); then
    if [[ $kind != vcan ]]; then
      echo "$PROG: $ifc exists but is not a vcan interface ($(ip link show dev "$ifc" | sed -n 2p | awk '{print $1}')); not touching it" >&2
      exit 1
    fi
    if is_up "$ifc"; then
      echo "$PROG: $ifc: already up"
      continue
    fi
    is_root || need_root "bringing $ifc up"
    err=$(ip link set up dev "$ifc" 2>&1) || { echo "$PROG: ip link set up dev $ifc: $err" >&2; exit 1; }
    echo "$PROG: $ifc: brought up"
    continue
  fi
  is_root || need_root "creating $ifc"
  if ! err=$(ip link add dev "$ifc" type vcan 2>&1); then
    if grep -qiE 'unknown device type|not supported|no such device' <<<"$err"; then
      if [[ -z $tried_modprobe ]]; then
        if command -v modprobe >/dev/null 2>&1; then
          tried_modprobe=$(modprobe vcan 2>&1 && echo "loaded") || true
          [[ -n $tried_modprobe ]] || tried_modprobe="failed"
        else
          tried_modprobe="modprobe not installed (kmod)"
        fi
        tried_modprobe=$(tr '\n' ' ' <<<"$tried_modprobe")
      fi
      ip link add dev "$ifc" type vcan >/dev/null 2>&1 || no_can "$(tr '\n' ' ' <<<"$err")" "$tried_modprobe"
    else
      echo "$PROG: ip link add dev $ifc type vcan: $err" >&2
      exit 1
    fi
  fi
  err=$(ip link set up dev "$ifc" 2>&1) || { echo "$PROG: ip link set up dev $ifc: $err" >&2; exit 1; }
  echo "$PROG: $ifc: created and up"
done
exit 0
