// solar-target-gamepad: a virtual gamepad through the kernel's uinput, moved by a script on
// stdin (the emulated car computer's "person"): lines "axis CODE VALUE", "key CODE 0|1",
// "sleep MS". Prints the event device it became, then plays the script.
#include <fcntl.h>
#include <linux/uinput.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

namespace {
int g_fd = -1;

void emit(int type, int code, int value) {
    input_event e{};
    e.type = static_cast<__u16>(type);
    e.code = static_cast<__u16>(code);
    e.value = value;
    if (::write(g_fd, &e, sizeof(e)) != static_cast<ssize_t>(sizeof(e)))
        std::perror("uinput write");
}
}  // namespace

int main() {
    g_fd = ::open("/dev/uinput", O_WRONLY | O_NONBLOCK);
    if (g_fd < 0) {
        std::perror("/dev/uinput");
        return 1;
    }
    ::ioctl(g_fd, UI_SET_EVBIT, EV_KEY);
    ::ioctl(g_fd, UI_SET_EVBIT, EV_ABS);
    for (const int k : {BTN_SOUTH, BTN_EAST, BTN_WEST, BTN_NORTH}) ::ioctl(g_fd, UI_SET_KEYBIT, k);
    for (const int a : {ABS_X, ABS_Y}) {
        ::ioctl(g_fd, UI_SET_ABSBIT, a);
        uinput_abs_setup abs{};
        abs.code = static_cast<__u16>(a);
        abs.absinfo.minimum = -32768;
        abs.absinfo.maximum = 32767;
        ::ioctl(g_fd, UI_ABS_SETUP, &abs);
    }
    uinput_setup setup{};
    setup.id.bustype = BUS_USB;
    setup.id.vendor = 0x045e;  // an Xbox-like pad
    setup.id.product = 0x028e;
    std::snprintf(setup.name, sizeof(setup.name), "solar virtual gamepad");
    if (::ioctl(g_fd, UI_DEV_SETUP, &setup) < 0 || ::ioctl(g_fd, UI_DEV_CREATE) < 0) {
        std::perror("UI_DEV_CREATE");
        return 1;
    }
    char sys[64] = {};
    ::ioctl(g_fd, UI_GET_SYSNAME(sizeof(sys)), sys);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // devtmpfs makes the node
    std::printf("/sys/devices/virtual/input/%s\n", sys);
    std::fflush(stdout);
    std::string line;
    while (std::getline(std::cin, line)) {
        std::istringstream in(line);
        std::string what;
        int a = 0, b = 0;
        in >> what >> a >> b;
        if (what == "sleep") {
            std::this_thread::sleep_for(std::chrono::milliseconds(a));
        } else if (what == "axis" || what == "key") {
            emit(what == "axis" ? EV_ABS : EV_KEY, a, b);
            emit(EV_SYN, SYN_REPORT, 0);
        }
    }
    ::ioctl(g_fd, UI_DEV_DESTROY);
    ::close(g_fd);
    return 0;
}
