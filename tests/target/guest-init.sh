#!/bin/sh
# /init of the emulated car computer (busybox): loads the drivers, makes vcan0, a virtual
# gamepad, a fake sysfs PWM tree, then runs solar-selftest and a short solar-drive session,
# and prints SOLAR-TARGET lines that tests/target/run-target.sh reads from the serial console.
/bin/busybox --install -s /bin
export PATH=/bin:/solar
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
mount -t tmpfs tmp /tmp
mkdir -p /var/lib/solar /etc/solar
say() { echo "SOLAR-TARGET: $*"; }
fail=0
check() { # name condition-result detail
  if [ "$2" = 0 ]; then say "PASS $1: $3"; else say "FAIL $1: $3"; fail=1; fi
}

for m in $(cat /modules/order); do
  case "$m" in
    vivid.ko) insmod "/modules/$m" n_devs=1 node_types=0x1 || say "FAIL insmod $m" ;;
    *) insmod "/modules/$m" || say "FAIL insmod $m" ;;
  esac
done
ip link add dev vcan0 type vcan && ip link set up vcan0
say "kernel $(uname -r) $(uname -m), modules: $(cut -d' ' -f1 /proc/modules | tr '\n' ' ')"

# The fake sysfs PWM tree (the emulated board has no PWM chip).
for ch in 0 1; do
  d=/tmp/pwm/pwmchip0/pwm$ch
  mkdir -p $d
  for f in enable period duty_cycle polarity; do echo 0 > $d/$f; done
done
echo 2 > /tmp/pwm/pwmchip0/npwm
: > /tmp/pwm/pwmchip0/export

# The person's gamepad: a uinput device moved by a script through a FIFO (fd 3 here; every
# other process is started without it, so closing it ends the script and the gamepad).
mkfifo /tmp/pad
solar-target-gamepad < /tmp/pad > /tmp/pad.sys &
exec 3> /tmp/pad
pad() { echo "$*" >&3; }
for i in 1 2 3 4 5 6 7 8 9 10; do [ -s /tmp/pad.sys ] && break; sleep 0.2; done
event=$(ls "$(cat /tmp/pad.sys)" | grep '^event' | head -1)
say "virtual gamepad /dev/input/$event"

cat > /etc/solar/car.toml <<TOML
[camera]
device = "/dev/video0"
width = 320
height = 240
format = "yuyv"
fps = 30
roi_top_row = 60
[servo]
kind = "sysfs_pwm"
sysfs_root = "/tmp/pwm"
[rc]
kind = "gamepad"
device = "/dev/input/$event"
[can]
interface = "vcan0"
[storage]
folder = "/var/lib/solar"
[watchdog]
device = "/dev/watchdog"
timeout_s = 10
TOML

say "solar-selftest begins"
solar-selftest --config /etc/solar/car.toml > /tmp/selftest.log 2>&1 3>&-
st=$?
sed 's/^/SOLAR-TARGET: selftest| /' /tmp/selftest.log
# Every check must pass and none be skipped (this guest has every device), the control loop's
# 50 ms budget included: the guest's clock counts instructions (run-target.sh, -icount), so its
# step time is the guest's, not the host's.
loop_line=$(grep -E '(PASS|FAIL) control_loop:' /tmp/selftest.log | head -1)
sst=1
if [ "$st" = 0 ] && tail -1 /tmp/selftest.log | grep -q ', 0 skipped$'; then sst=0; fi
check selftest $sst "exit $st, $(tail -1 /tmp/selftest.log); control loop: ${loop_line#*: }"

say "solar-drive begins"
candump -L vcan0 > /tmp/candump.log 3>&- &
dump=$!
solar-drive --config /etc/solar/car.toml > /tmp/drive.log 2>&1 3>&- &
drive=$!
for i in $(seq 1 100); do grep -q "may arm\|REFUSES" /tmp/drive.log 2>/dev/null && break; sleep 0.2; done
sleep 1
# Teach: the switch to the middle (X), then steer left and right with a little throttle.
pad key 307 1; pad key 307 0
pad axis 1 -6000
for i in 1 2 3 4; do pad axis 0 -20000; pad sleep 700; pad axis 0 20000; pad sleep 700; done
pad axis 0 0; pad axis 1 0; pad sleep 500
# The steering servo's duty follows the stick while teaching (sampled through the fake sysfs).
duties=""
for i in 1 2 3 4 5 6 7 8 9 10 11 12; do duties="$duties $(cat /tmp/pwm/pwmchip0/pwm0/duty_cycle)"; sleep 0.5; done
sleep 1
# The host over CAN: auto-steer as the auto flavour and the left branch (commands need two
# counter steps to be trusted), then the switch to auto (Y): the car steers itself.
for n in 1 2 3; do cansend vcan0 "$(solar-target-can pack-command 0 2 1 1.0 $n)"; sleep 0.05; done
sleep 0.5
pad key 308 1; pad key 308 0
sleep 1.5
# A CAN disarm: the car stops and holds until the switch goes low.
cansend vcan0 "$(solar-target-can pack-command 2 0 1 1.0 4)"
sleep 1
# Error frames as a controller reports them (CAN_ERR_FLAG ids): error-passive, bus-off, then
# restarted (vcan has no controller of its own, so they are sent into the bus).
cansend vcan0 20000004#0010000000000000; sleep 0.3
cansend vcan0 20000040#0000000000000000; sleep 0.3
cansend vcan0 20000100#0000000000000000; sleep 0.3
# The switch low, then teach again, then the camera is unplugged (the vivid device unbound),
# and plugged in again (bound): the camera reopens; the car stays in failsafe until the switch.
pad key 304 1; pad key 304 0; pad sleep 300; pad key 307 1; pad key 307 0
sleep 1.5
echo vivid.0 > /sys/bus/platform/drivers/vivid/unbind
sleep 1
echo vivid.0 > /sys/bus/platform/drivers/vivid/bind
sleep 2
kill -TERM $drive
wait $drive
drive_rc=$?
kill $dump
sed 's/^/SOLAR-TARGET: drive| /' /tmp/drive.log

grep -q "may arm" /tmp/drive.log; check drive-armable $? "$(grep 'solar-drive: model' /tmp/drive.log)"
grep -q "mode teach" /tmp/drive.log; check gamepad-teach $? "$(grep -o '[0-9]* lessons' /tmp/drive.log | tail -1) from the gamepad"
distinct=$(echo $duties | tr ' ' '\n' | sort -u | wc -l)
[ "$distinct" -ge 3 ]; check servo-follows-stick $? "steering duty_cycle samples:$duties"
lessons=$(grep -o '[0-9]* lessons' /tmp/drive.log | tail -1 | cut -d' ' -f1)
[ "${lessons:-0}" -gt 50 ]; check lessons $? "${lessons:-0} lessons (more than 50)"
grep -q "route prior 1" /tmp/drive.log; check can-route $? "the left route prior from cansend"
grep -q "mode auto_steer" /tmp/drive.log; check can-mode $? "the auto flavour from cansend (auto_steer)"
sed -n '/mode auto_steer/,$p' /tmp/drive.log | grep -q "mode disarmed"; check can-disarm $? "disarmed by cansend"
line=$(grep "failsafe cause 1" /tmp/drive.log | tail -1)
ms=$(echo "$line" | sed -n 's/.* \([0-9]*\) ms after the last frame/\1/p')
[ -n "$ms" ] && [ "$ms" -le 100 ]; check camera-loss-failsafe $? "${line:-no failsafe} (at most 100 ms)"
grep -q "camera reopened" /tmp/drive.log; check camera-reopen $? "$(grep 'camera reopened' /tmp/drive.log)"
sed -n '/camera reopened/,$p' /tmp/drive.log | grep -q "mode teach\|mode auto" && r=1 || r=0
check failsafe-holds $r "no mode but failsafe after the camera came back (the switch was not moved)"
grep -q "CAN bus error-passive" /tmp/drive.log && grep -q "CAN bus bus-off" /tmp/drive.log &&
  sed -n '/CAN bus bus-off/,$p' /tmp/drive.log | grep -q "CAN bus error-active"
check can-error-states $? "$(grep 'CAN bus' /tmp/drive.log | tr '\n' ' ')"
decoded=$(solar-target-can decode /tmp/candump.log)
# One gap in the telemetry's counter: the frames the car could not send while bus-off.
echo "$decoded" | grep -q "(counter gaps 1)" && echo "$decoded" | grep -q "modes 0 1 2 5$" &&
  echo "$decoded" | grep -q "highest failsafe cause 1"
check candump-telemetry $? "$decoded"
[ "$drive_rc" = 0 ]; check drive-exit $? "exit $drive_rc"
# A failed pre-arm check: the servo's PWM chip is missing. solar-drive never arms: it says
# which check failed, leaves the outputs neutral and exits 3 (systemd would start it again).
sed 's|sysfs_root = "/tmp/pwm"|sysfs_root = "/tmp/no-pwm"|' /etc/solar/car.toml > /tmp/bad.toml
pad key 304 1; pad key 304 0; pad sleep 200   # the switch low: only the servo check fails
sleep 0.5
solar-drive --config /tmp/bad.toml > /tmp/refused.log 2>&1 3>&-
refused_rc=$?
sed 's/^/SOLAR-TARGET: refused| /' /tmp/refused.log
[ "$refused_rc" = 3 ] && grep -q "refused: pre-arm check failed: servo" /tmp/refused.log &&
  ! grep -q "mode teach" /tmp/refused.log
check prearm-refusal $? "exit $refused_rc, $(grep 'refused:' /tmp/refused.log)"

# The build with the fixed-point learner (solar-drive-fixed, q16_16): the float model the runs
# above saved is refused (scalar_mismatch) and put aside; it starts empty, learns from the
# gamepad and saves a model of its own at the end.
solar-drive-fixed --config /etc/solar/car.toml > /tmp/fixed.log 2>&1 3>&- &
drive=$!
for i in $(seq 1 100); do grep -q "may arm\|REFUSES" /tmp/fixed.log 2>/dev/null && break; sleep 0.2; done
pad key 307 1; pad key 307 0
pad axis 1 -6000
for i in 1 2 3; do pad axis 0 -20000; pad sleep 700; pad axis 0 20000; pad sleep 700; done
pad axis 0 0; pad axis 1 0; pad key 304 1; pad key 304 0; pad sleep 300
sleep 5.5   # the gamepad plays the 4.5 s above (pad returns at once)
kill -TERM $drive
wait $drive
fixed_rc=$?
sed 's/^/SOLAR-TARGET: fixed| /' /tmp/fixed.log
grep -q "model refused (scalar_mismatch: this build learns in fixed q16_16" /tmp/fixed.log &&
  grep -q "may arm" /tmp/fixed.log
check fixed-refuses-float-model $? "$(grep 'solar-drive: model' /tmp/fixed.log)"
fixed_lessons=$(grep -o '[0-9]* lessons' /tmp/fixed.log | tail -1 | cut -d' ' -f1)
[ "$fixed_rc" = 0 ] && [ "${fixed_lessons:-0}" -gt 30 ] && grep -q "final save written" /tmp/fixed.log
learned=$?
# (Reported, not judged: loop-overrun failsafes, cause 4. Its teaching steps cost about three
# times the float car's instructions, near this machine's 50 ms budget; see the README.)
overruns=$(grep -c "failsafe cause 4" /tmp/fixed.log)
check fixed-learns $learned "exit $fixed_rc, $(grep 'stopped:' /tmp/fixed.log); $overruns loop-overrun failsafes"
# Booted again, the fixed build loads the model it saved. (The float run below refuses it in
# turn, as scalar_mismatch, and starts empty: it only needs the gamepad.)
solar-drive-fixed --config /etc/solar/car.toml > /tmp/fixed2.log 2>&1 3>&- &
drive=$!
for i in $(seq 1 100); do grep -q "may arm\|REFUSES" /tmp/fixed2.log 2>/dev/null && break; sleep 0.2; done
kill -TERM $drive
wait $drive
sed 's/^/SOLAR-TARGET: fixed2| /' /tmp/fixed2.log
grep -q "solar-drive: model loaded" /tmp/fixed2.log
check fixed-reloads $? "$(grep 'solar-drive: model' /tmp/fixed2.log)"

# The gamepad goes away mid-drive (the uinput device destroyed): a lost RC, failsafe (cause 2).
solar-drive --config /etc/solar/car.toml > /tmp/unplug.log 2>&1 3>&- &
drive=$!
for i in $(seq 1 100); do grep -q "may arm\|REFUSES" /tmp/unplug.log 2>/dev/null && break; sleep 0.2; done
pad key 307 1; pad key 307 0; pad axis 1 -6000; pad sleep 1000
sleep 1.5
exec 3>&-   # the script ends: the virtual gamepad is destroyed (no other process holds the FIFO)
sleep 1
kill -TERM $drive
wait $drive
sed 's/^/SOLAR-TARGET: unplug| /' /tmp/unplug.log
grep -q "model refused (scalar_mismatch: this build learns in float32" /tmp/unplug.log
check float-refuses-fixed-model $? "$(grep 'solar-drive: model' /tmp/unplug.log)"
sed -n '/mode teach/,$p' /tmp/unplug.log | grep -q "failsafe cause 2"
check gamepad-unplugged $? "$(grep 'failsafe' /tmp/unplug.log | head -1)"
if [ $fail = 0 ]; then say "RESULT PASS"; else say "RESULT FAIL"; fi
poweroff -f
