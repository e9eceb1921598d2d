#!/bin/sh
# /init of the vcan VM: scripts/vcan-vm.sh copies this file into the initramfs, next to a static
# busybox and the kernel modules listed in /lib/modules/order (loaded in that order with insmod:
# the Debian kernel ships no modules.dep we could use without depmod). PID 1, busybox sh.
#
# Contract with the host (scripts/vcan-vm.sh):
#   9p export "job"  (writable): run.sh (the command, its cwd and environment, bash syntax) and
#                    mounts ("TAG required|optional|ro PATH" lines: exports to mount at (ro: read-only)
#                    PATH; an optional one that fails is skipped with a warning);
#                    this init writes rc (the command's exit status) or vmerror (why it could not run).
#   9p export "host" (read-only): the host's /, mounted at /newroot; the command runs chrooted there.
#   ttyS0 = console (kernel + this script's messages), ttyS1 = command stdout, ttyS2 = stderr.
# The guest gets fresh proc, sys, devtmpfs, devpts, a tmpfs on /tmp and /dev/shm, and vcan0 and
# vcan1 up. The machine powers off when the command ends.

export PATH=/bin:/sbin:/usr/bin:/usr/sbin
/bin/busybox mkdir -p /proc /sys /dev /sbin /usr/bin /usr/sbin /job /newroot
/bin/busybox --install -s
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev 2>/dev/null

say() { echo "vcan-vm-init: [$(cut -d" " -f1 /proc/uptime) s] $*"; }
fail() {
  say "ERROR: $*"
  if [ -w /job ]; then echo "$*" > /job/vmerror; fi
  sync
  poweroff -f
  sleep 60
}

P9=trans=virtio,version=9p2000.L,msize=262144

while read -r mod; do
  [ -n "$mod" ] || continue
  insmod "/lib/modules/$mod.ko" || fail "insmod $mod failed"
done < /lib/modules/order

mount -t 9p -o "$P9" job /job || fail "cannot mount the job export"
[ -f /job/run.sh ] || fail "no run.sh in the job export"

mount -t 9p -o "$P9,ro,cache=loose" host /newroot || fail "cannot mount the host root (9p tag host)"
R=/newroot
mount -t proc proc $R/proc || fail "mount proc"
mount -t sysfs sysfs $R/sys || fail "mount sysfs"
mount -t devtmpfs devtmpfs $R/dev || fail "mount devtmpfs"
mkdir -p $R/dev/pts $R/dev/shm
mount -t devpts -o ptmxmode=0666 devpts $R/dev/pts || fail "mount devpts"
mount -t tmpfs -o mode=1777 tmpfs $R/dev/shm || fail "mount /dev/shm"
mount -t tmpfs -o mode=1777 tmpfs $R/tmp || fail "mount tmpfs on /tmp"

# Writable exports, at the host path, over the read-only root (or inside the tmpfs /tmp).
if [ -f /job/mounts ]; then
  while read -r tag need path; do
    [ -n "$tag" ] || continue
    mkdir -p "$R$path" 2>/dev/null
    opts=$P9
    [ "$need" = ro ] && opts="$P9,ro"
    if ! mount -t 9p -o "$opts" "$tag" "$R$path"; then
      [ "$need" = optional ] || fail "cannot mount export $tag ($need) at $path"
      say "warning: $path vanished on the host; it stays read-only (absent) in the VM"
    fi
  done < /job/mounts
fi

# Real CAN interfaces. Prefer the host's iproute2 (via the chroot); busybox ip as a fallback.
ipc() { chroot $R ip "$@" 2>/dev/null || ip "$@"; }
ipc link set up dev lo
for ifc in vcan0 vcan1; do
  ipc link add dev $ifc type vcan || fail "ip link add dev $ifc type vcan failed"
  ipc link set up dev $ifc || fail "ip link set up $ifc failed"
done

stty -F /dev/ttyS1 raw -echo 2>/dev/null || fail "no ttyS1 for the command's stdout"
stty -F /dev/ttyS2 raw -echo 2>/dev/null || fail "no ttyS2 for the command's stderr"
mkdir -p $R/tmp/.vcan-vm
cp /job/run.sh $R/tmp/.vcan-vm/run.sh || fail "cannot copy run.sh"
# The command writes into pipes, not the serial ports, so that it sees no terminal (no colours,
# ordinary buffering); cat copies the pipes to ttyS1/ttyS2 as the bytes come.
mkfifo /out.fifo /err.fifo || fail "mkfifo failed"
cat /out.fifo > /dev/ttyS1 &
cat_out=$!
cat /err.fifo > /dev/ttyS2 &
cat_err=$!
say "vcan0 and vcan1 up; running the command"
chroot $R /bin/bash /tmp/.vcan-vm/run.sh < /dev/null > /out.fifo 2> /err.fifo
rc=$?
# Let the copies drain; a background process of the command that keeps the pipes open gets 3 s.
for _ in 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30; do
  kill -0 $cat_out 2>/dev/null || kill -0 $cat_err 2>/dev/null || break
  sleep 0.1
done
echo "$rc" > /job/rc
say "command exited with status $rc"
sync
poweroff -f
sleep 60
