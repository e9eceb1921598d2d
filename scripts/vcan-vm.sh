#!/usr/bin/env bash
# Run a command inside a small Linux VM that has real SocketCAN: vcan0 and vcan1 up.
#
#   scripts/vcan-vm.sh [--timeout S] [--results DIR]... [--env NAME]... [--verbose] -- CMD [ARGS...]
#
# For hosts whose kernel has no CAN (see ../shared/notes/vcan-microvm.md). The VM boots Debian's
# own kernel (the package linux-image-amd64 depends on, fetched with `apt-get download`, never
# installed) under qemu's software emulation (TCG: KVM guests hang on these machines) with an
# initramfs of busybox-static, the virtio/9p/CAN modules and scripts/lib/vcan-vm-init.sh.
# Inside the guest:
#   - the host's / is mounted read-only over 9p and CMD runs chrooted into it, so the host's
#     programs (ctest, candump, cansend, python3, the project's binaries) run unchanged;
#   - every --results DIR is writable, at the same path (default: every <repo>/build* folder);
#     /tmp and /dev/shm are private tmpfs; everything else is read-only;
#   - cwd is the caller's cwd; the environment is PATH, HOME, LANG, CTEST_OUTPUT_ON_FAILURE,
#     CTEST_PARALLEL_LEVEL, ASAN/UBSAN/LSAN_OPTIONS, every VCAN_*, TETHER_* and GTEST_* variable,
#     plus each --env NAME; stdin is /dev/null.
# CMD's stdout and stderr stream live to this script's stdout and stderr (two serial ports); its
# exit status becomes this script's. Other exit statuses: 2 bad usage, 124 --timeout expired
# (qemu killed), 125 the VM could not run CMD (the reason and the console log are printed).
#
# The kernel and initramfs are cached in ${VCAN_VM_CACHE:-<repo>/build/vcan-vm}; they are rebuilt
# when this script's init, busybox or the cached kernel change, or with VCAN_VM_REFRESH=1 (which
# also downloads the kernel package again). Packages: qemu-system-x86, busybox-static, cpio,
# apt (apt-get download), dpkg (dpkg-deb), util-linux (flock).
# Tuning: VCAN_VM_MEM_MB (1024), VCAN_VM_CPUS (2), VCAN_VM_QEMU_CPU (max), VCAN_VM_KEEP=1 keeps the
# job folder, VCAN_VM_TIMING=1 prints where the time went.
set -uo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
PROG=vcan-vm.sh
CACHE=${VCAN_VM_CACHE:-$ROOT/build/vcan-vm}
INIT_SRC=$ROOT/scripts/lib/vcan-vm-init.sh
MODULES=(
  drivers/virtio/virtio_ring drivers/virtio/virtio drivers/virtio/virtio_pci_modern_dev
  drivers/virtio/virtio_pci_legacy_dev drivers/virtio/virtio_pci fs/netfs/netfs fs/fscache/fscache
  net/9p/9pnet net/9p/9pnet_virtio fs/9p/9p net/can/can net/can/can-raw net/can/can-gw
  drivers/net/can/dev/can-dev drivers/net/can/vcan
)

usage() {
  cat >&2 <<EOF
usage: scripts/vcan-vm.sh [--timeout S] [--results DIR]... [--env NAME]... [--verbose] -- CMD [ARGS...]
  Runs CMD in a qemu VM with real vcan0 and vcan1 (for hosts whose kernel has no CAN).
  --timeout S    kill the VM and fail (exit 124) after S seconds (default 300)
  --results DIR  writable in the VM at the same path (repeatable; default: <repo>/build*)
  --env NAME     also pass the variable NAME into the VM (repeatable)
  --verbose      show the VM's console (kernel and init messages) on stderr
EOF
}
die_usage() { echo "$PROG: $*" >&2; usage; exit 2; }
die() { echo "$PROG: $*" >&2; exit 125; }
log() { echo "$PROG: $*" >&2; }

timeout_s=300
results=()
extra_env=()
verbose=0
while [[ $# -gt 0 ]]; do
  case $1 in
    --timeout) [[ $# -ge 2 ]] || die_usage "--timeout needs a value"; timeout_s=$2; shift 2 ;;
    --timeout=*) timeout_s=${1#*=}; shift ;;
    --results) [[ $# -ge 2 ]] || die_usage "--results needs a folder"; results+=("$2"); shift 2 ;;
    --results=*) results+=("${1#*=}"); shift ;;
    --env) [[ $# -ge 2 ]] || die_usage "--env needs a variable name"; extra_env+=("$2"); shift 2 ;;
    --env=*) extra_env+=("${1#*=}"); shift ;;
    --verbose|-v) verbose=1; shift ;;
    -h|--help) usage; exit 0 ;;
    --) shift; break ;;
    *) die_usage "unexpected argument '$1' (the command goes after --)" ;;
  esac
done
[[ $# -ge 1 ]] || die_usage "no command given (put it after --)"
[[ $timeout_s =~ ^[0-9]+$ && $timeout_s -ge 1 ]] || die_usage "--timeout wants whole seconds >= 1, got '$timeout_s'"
for n in "${extra_env[@]}"; do
  [[ $n =~ ^[A-Za-z_][A-Za-z0-9_]*$ ]] || die_usage "--env wants a variable name, got '$n'"
done

# ---- tools on the host
need() { command -v "$1" >/dev/null 2>&1 || die "'$1' not found: install the package $2 (scripts/setup.sh does)"; }
need qemu-system-x86_64 qemu-system-x86
need cpio cpio
need flock util-linux
need timeout coreutils
BUSYBOX=${VCAN_VM_BUSYBOX:-/bin/busybox}
[[ -x $BUSYBOX ]] || die "$BUSYBOX not found: install busybox-static (scripts/setup.sh does)"
if LC_ALL=C ldd "$BUSYBOX" 2>&1 | grep -q '=>'; then
  die "$BUSYBOX is dynamically linked; the VM needs a static one: apt-get install busybox-static"
fi
[[ -f $INIT_SRC ]] || die "missing $INIT_SRC"

# ---- kernel + initramfs, cached
fetch_kernel() {  # -> $CACHE/kernel/{vmlinuz,modules/*.ko,version}
  local pkg dl rc
  pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-/ {print $2; exit}')
  if [[ -z $pkg ]]; then
    log "apt-cache knows no linux-image-amd64: running apt-get update"
    apt-get update -qq >&2 || die "apt-get update failed"
    pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-/ {print $2; exit}')
    [[ -n $pkg ]] || die "cannot find the package linux-image-amd64 depends on (apt-cache depends linux-image-amd64)"
  fi
  dl=$CACHE/download
  rm -rf "$dl"; mkdir -p "$dl"
  log "downloading $pkg (apt-get download, about 70 MB; not installed)"
  (cd "$dl" && apt-get download "$pkg" >&2); rc=$?
  if [[ $rc -ne 0 ]]; then
    log "apt-get download failed: running apt-get update and retrying"
    apt-get update -qq >&2 || die "apt-get update failed"
    (cd "$dl" && apt-get download "$pkg" >&2) || die "apt-get download $pkg failed"
  fi
  local deb
  deb=$(ls "$dl"/*.deb 2>/dev/null | head -1)
  [[ -n $deb ]] || die "apt-get download left no .deb in $dl"
  log "unpacking $(basename "$deb") with dpkg-deb -x"
  dpkg-deb -x "$deb" "$dl/x" || die "dpkg-deb -x $deb failed"
  local vmlinuz kver
  vmlinuz=$(ls "$dl"/x/boot/vmlinuz-* 2>/dev/null | head -1)
  [[ -n $vmlinuz ]] || die "no boot/vmlinuz-* in $deb"
  kver=${vmlinuz##*/vmlinuz-}
  local k=$CACHE/kernel.new
  rm -rf "$k"; mkdir -p "$k/modules"
  cp "$vmlinuz" "$k/vmlinuz"
  local m base src
  for m in "${MODULES[@]}"; do
    base=$dl/x/lib/modules/$kver/kernel/$m
    if [[ -f $base.ko ]]; then cp "$base.ko" "$k/modules/"
    elif [[ -f $base.ko.xz ]]; then xz -dc "$base.ko.xz" > "$k/modules/${m##*/}.ko" || die "xz -d $base.ko.xz"
    elif [[ -f $base.ko.zst ]]; then zstd -qdc "$base.ko.zst" > "$k/modules/${m##*/}.ko" || die "zstd -d $base.ko.zst"
    else
      src=$(grep -c "/${m##*/}.ko" "$dl/x/lib/modules/$kver/modules.builtin" 2>/dev/null)
      [[ ${src:-0} -gt 0 ]] && continue  # built into this kernel: nothing to load
      die "kernel $kver has no module $m"
    fi
    echo "${m##*/}" >> "$k/modules/order"
  done
  # Under TCG the guest's own XZ decompression of the bzImage costs seconds on every boot. With
  # CONFIG_PVH the uncompressed ELF vmlinux boots directly (qemu's PVH entry): unpack it once here.
  echo vmlinuz > "$k/boot"
  if grep -q '^CONFIG_PVH=y' "$dl/x/boot/config-$kver" 2>/dev/null && command -v xz >/dev/null; then
    local off
    off=$(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$k/vmlinuz" | head -1 | cut -d: -f1)
    if [[ -n $off ]]; then
      tail -c +"$((off + 1))" "$k/vmlinuz" | xz -dc > "$k/vmlinux" 2>/dev/null
      if [[ $(head -c 4 "$k/vmlinux" | od -An -tx1 | tr -d ' ') == 7f454c46 ]]; then
        echo vmlinux > "$k/boot"
      else
        rm -f "$k/vmlinux"
      fi
    fi
  fi
  echo "$pkg $(dpkg-deb -f "$deb" Version) $kver" > "$k/version"
  rm -rf "$CACHE/kernel" "$dl"
  mv "$k" "$CACHE/kernel"
}

build_initramfs() {  # $1 = key -> $CACHE/initramfs.cpio.gz
  local w=$CACHE/initramfs.work
  rm -rf "$w"; mkdir -p "$w"/{bin,lib/modules,proc,sys,dev,job,newroot}
  cp "$BUSYBOX" "$w/bin/busybox"
  ln -s busybox "$w/bin/sh"
  cp "$INIT_SRC" "$w/init"; chmod 755 "$w/init"
  cp "$CACHE"/kernel/modules/*.ko "$CACHE/kernel/modules/order" "$w/lib/modules/"
  (cd "$w" && find . -print0 | LC_ALL=C sort -z | cpio --null -o -H newc --quiet | gzip -1) \
    > "$CACHE/initramfs.cpio.gz.new" || die "cpio of the initramfs failed"
  mv "$CACHE/initramfs.cpio.gz.new" "$CACHE/initramfs.cpio.gz"
  echo "$1" > "$CACHE/initramfs.key"
  rm -rf "$w"
}

prepare() {
  mkdir -p "$CACHE" || die "cannot create the cache folder $CACHE"
  exec 9> "$CACHE/.lock"
  flock 9 || die "cannot lock $CACHE/.lock"
  if [[ ${VCAN_VM_REFRESH:-0} == 1 || ! -f $CACHE/kernel/version || ! -f $CACHE/kernel/boot ||
        ! -f $CACHE/kernel/$(cat "$CACHE/kernel/boot" 2>/dev/null) ]]; then
    local t0=$SECONDS
    fetch_kernel
    log "kernel cached in $CACHE/kernel ($(cat "$CACHE/kernel/version"), boots $(cat "$CACHE/kernel/boot"); $((SECONDS - t0)) s)"
  fi
  local key
  key=$( { cat "$CACHE/kernel/version"; sha256sum "$INIT_SRC" "$BUSYBOX" | cut -d' ' -f1; } | sha256sum | cut -d' ' -f1)
  if [[ ! -f $CACHE/initramfs.cpio.gz || "$(cat "$CACHE/initramfs.key" 2>/dev/null)" != "$key" ]]; then
    build_initramfs "$key"
    log "initramfs built: $CACHE/initramfs.cpio.gz"
  fi
  exec 9>&-
}

t_start=$(date +%s.%N)
prepare

# ---- the job: command, cwd, environment, writable exports
JOB=$(mktemp -d "${TMPDIR:-/tmp}/vcan-vm-job.XXXXXX") || die "mktemp failed"
cleanup() { [[ ${VCAN_VM_KEEP:-0} == 1 ]] || rm -rf "$JOB"; }
trap cleanup EXIT

rw_need=required
if [[ ${#results[@]} -eq 0 ]]; then
  # Default: the repo's build folders. Others may delete theirs while the VM boots: optional.
  rw_need=optional
  for d in "$ROOT"/build*; do [[ -d $d ]] && results+=("$d"); done
fi
declare -A seen=()
rw=()
for d in "${results[@]}"; do
  mkdir -p -- "$d" 2>/dev/null
  [[ -d $d ]] || die "--results $d: not a folder"
  d=$(cd -- "$d" && pwd -P)
  [[ $d == / ]] && die "--results /: the host root stays read-only in the VM"
  [[ $d == *$'\n'* ]] && die "--results: folder names with newlines are not supported"
  [[ -n ${seen[$d]:-} ]] && continue
  seen[$d]=1; rw+=("$d")
done
if [[ ${#rw[@]} -gt 20 ]]; then
  [[ $rw_need == optional ]] || die "too many --results folders (${#rw[@]}; at most 20)"
  log "warning: ${#rw[@]} build folders; only the first 20 are writable in the VM (use --results)"
  rw=("${rw[@]:0:20}")
fi
# mount parents before children
if [[ ${#rw[@]} -gt 0 ]]; then
  mapfile -t rw < <(printf '%s\n' "${rw[@]}" | awk '{ print length($0) "\t" $0 }' | sort -n | cut -f2-)
fi

qemu_args=()
: > "$JOB/mounts"
i=0
# The guest's /tmp and /dev/shm are its own tmpfs, which would hide a checkout (or a cwd) that
# lives there on the host (CI clones into such places): export those read-only at the same path,
# mounted before the writable build folders inside them.
ro=()
for d in "$ROOT" "$PWD"; do
  d=$(cd -- "$d" && pwd -P)
  case $d in
    /tmp/*|/dev/shm/*)
      dup=0
      for e in "${ro[@]}" "${rw[@]}"; do [[ $d == "$e" || $d == "$e"/* ]] && dup=1; done
      [[ $dup == 1 ]] || ro+=("$d") ;;
  esac
done
for d in "${ro[@]}"; do
  printf 'ro%d ro %s\n' "$i" "$d" >> "$JOB/mounts"
  qemu_args+=(-virtfs "local,path=$d,mount_tag=ro$i,security_model=none,readonly=on,multidevs=remap")
  i=$((i + 1))
done
for d in "${rw[@]}"; do
  printf 'rw%d %s %s\n' "$i" "$rw_need" "$d" >> "$JOB/mounts"
  qemu_args+=(-virtfs "local,path=$d,mount_tag=rw$i,security_model=none,multidevs=remap")
  i=$((i + 1))
done

{
  echo '# generated by scripts/vcan-vm.sh'
  pass=(PATH HOME LANG CTEST_OUTPUT_ON_FAILURE CTEST_PARALLEL_LEVEL ASAN_OPTIONS UBSAN_OPTIONS LSAN_OPTIONS "${extra_env[@]}")
  while IFS= read -r n; do pass+=("$n"); done < <(compgen -e | grep -E '^(VCAN_|TETHER_|GTEST_)')
  for n in "${pass[@]}"; do
    [[ -n ${!n+x} ]] && printf 'export %s=%q\n' "$n" "${!n}"
  done
  echo 'export VCAN_VM=1'
  printf 'cd -- %q || { echo "vcan-vm.sh: cannot enter %q in the VM (the guest has its own /tmp; pass --results for folders there)" >&2; exit 125; }\n' "$PWD" "$PWD"
  printf 'exec'; printf ' %q' "$@"; printf '\n'
} > "$JOB/run.sh"

# qemu writes the serial ports into FIFOs; cat copies them to our stdout/stderr through the
# caller's own file descriptions (a path like /proc/self/fd/1 would get a separate file offset).
mkfifo "$JOB/out" "$JOB/err" "$JOB/con" || die "mkfifo in $JOB failed"
cat "$JOB/out" &
cat_out=$!
cat "$JOB/err" >&2 &
cat_err=$!
if [[ $verbose == 1 ]]; then cat "$JOB/con" >&2; else cat "$JOB/con" > "$JOB/console.log"; fi &
cat_con=$!
# shellcheck disable=SC2054  # commas separate qemu sub-options, not array elements
qemu_cmd=(
  qemu-system-x86_64 -accel tcg,thread=multi -cpu "${VCAN_VM_QEMU_CPU:-max}"
  -m "${VCAN_VM_MEM_MB:-1024}" -smp "${VCAN_VM_CPUS:-2}"
  -display none -monitor none -no-reboot -nic none -nodefaults
  -kernel "$CACHE/kernel/$(cat "$CACHE/kernel/boot")" -initrd "$CACHE/initramfs.cpio.gz"
  -append "console=ttyS0 quiet loglevel=3 panic=-1 random.trust_cpu=on tsc=reliable ${VCAN_VM_APPEND:-}"
  -chardev "file,id=con,path=$JOB/con" -serial chardev:con
  -chardev "file,id=out,path=$JOB/out" -serial chardev:out
  -chardev "file,id=err,path=$JOB/err" -serial chardev:err
  -virtfs "local,path=/,mount_tag=host,security_model=none,readonly=on,multidevs=remap"
  -virtfs "local,path=$JOB,mount_tag=job,security_model=none"
  "${qemu_args[@]}"
)
t_boot=$(date +%s.%N)
timeout -k 5 "$timeout_s" "${qemu_cmd[@]}" < /dev/null 2> "$JOB/qemu.err" &
qpid=$!
trap 'kill -TERM $qpid 2>/dev/null; wait $qpid; exit 130' INT TERM
wait $qpid
qrc=$?
trap - INT TERM
t_end=$(date +%s.%N)
# A cat still waiting for qemu to open its FIFO (qemu failed early) gets EOF from this.
for f in out err con; do exec 7<> "$JOB/$f"; exec 7>&-; done
wait $cat_out $cat_err $cat_con
t_end=$(date +%s.%N)

show_console() {
  [[ $verbose == 1 ]] && return
  mkdir -p "$CACHE" && cp -f "$JOB/console.log" "$CACHE/last-console.log" 2>/dev/null
  if [[ -s $JOB/console.log ]]; then
    log "last lines of the VM console (all of it: $CACHE/last-console.log):"
    tail -n 20 "$JOB/console.log" | sed 's/^/  | /' >&2
  fi
  if [[ -s $JOB/qemu.err ]]; then log "qemu said:"; sed 's/^/  | /' "$JOB/qemu.err" >&2; fi
}

if [[ $qrc -eq 124 || $qrc -eq 137 ]]; then
  log "TIMEOUT: '$*' did not finish within $timeout_s s (--timeout); qemu killed"
  show_console
  exit 124
fi
if [[ -f $JOB/vmerror ]]; then
  log "the VM could not run the command: $(cat "$JOB/vmerror")"
  show_console
  exit 125
fi
if [[ ! -f $JOB/rc ]]; then
  log "the VM ended (qemu status $qrc) without reporting the command's exit status"
  show_console
  exit 125
fi
rc=$(cat "$JOB/rc")
[[ $rc =~ ^[0-9]+$ ]] || die "bad exit status '$rc' from the VM"
if [[ ${VCAN_VM_TIMING:-0} == 1 ]]; then
  boot=$(sed -n 's/^vcan-vm-init: \[\([0-9.]*\) s\] vcan0 and vcan1 up.*/\1/p' "$JOB/console.log" 2>/dev/null)
  log "$(awk -v a="$t_start" -v b="$t_boot" -v c="$t_end" -v g="${boot:-?}" 'BEGIN { printf "timing: prepare %.2f s, VM (boot + command + poweroff) %.2f s, guest uptime when the command started %s s", b - a, c - b, g }')"
fi
exit "$rc"
