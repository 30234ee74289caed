// solar-target-can: the drive's CAN protocol (apps/drive/solar.dbc) for the emulated car's
// test. `pack-command ARM MODE ROUTE SPEED COUNTER` prints a cansend argument ("100#...");
// `decode FILE` reads a `candump -L` log and summarises the car's telemetry.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <string>

#include "drive/can_protocol.hpp"

namespace can = solar::drive::can;

int main(int argc, char** argv) {
    const std::string cmd = argc > 1 ? argv[1] : "";
    if (cmd == "pack-command" && argc == 7) {
        can::Command c;
        c.arm = static_cast<can::ArmRequest>(std::stoi(argv[2]));
        c.mode = static_cast<can::ModeRequest>(std::stoi(argv[3]));
        c.route = static_cast<can::RoutePrior>(std::stoi(argv[4]));
        c.speed_limit_mps = std::stod(argv[5]);
        c.counter = static_cast<std::uint8_t>(std::stoi(argv[6]));
        const solar::hal::CanFrame f = can::pack(c);
        std::printf("%03X#", f.id);
        for (int i = 0; i < f.dlc; ++i) std::printf("%02X", f.data[static_cast<std::size_t>(i)]);
        std::printf("\n");
        return 0;
    }
    if (cmd == "decode" && argc == 3) {
        std::ifstream in(argv[2]);
        std::string line;
        long telemetry = 0, status = 0, bad_counter = 0, other = 0;
        int last_counter = -1;
        std::set<int> modes;
        long failsafe = 0, armed = 0, max_cause = 0;
        while (std::getline(in, line)) {
            // "(1700000000.123456) vcan0 200#0102030405060708"
            const auto hash = line.find('#');
            const auto space = line.rfind(' ', hash);
            if (hash == std::string::npos || space == std::string::npos) continue;
            solar::hal::CanFrame f;
            f.id = static_cast<std::uint32_t>(
                std::stoul(line.substr(space + 1, hash - space - 1), nullptr, 16));
            const std::string hex = line.substr(hash + 1);
            f.dlc = static_cast<std::uint8_t>(hex.size() / 2);
            for (std::size_t i = 0; i < f.dlc && i < 8; ++i)
                f.data[i] =
                    static_cast<std::uint8_t>(std::stoul(hex.substr(2 * i, 2), nullptr, 16));
            const can::Message* m = can::find_message(f.id);
            if (m && f.id == can::kIdTelemetry && f.dlc == m->dlc) {
                const can::Telemetry t = can::unpack_telemetry(f);
                if (last_counter >= 0 && t.counter != ((last_counter + 1) & 255)) ++bad_counter;
                last_counter = t.counter;
                modes.insert(t.mode);
                failsafe += t.failsafe ? 1 : 0;
                armed += t.armed ? 1 : 0;
                ++telemetry;
            } else if (m && f.id == can::kIdStatus && f.dlc == m->dlc) {
                const can::Status s = can::unpack_status(f);
                if (s.failsafe_cause > max_cause) max_cause = s.failsafe_cause;
                ++status;
            } else {
                ++other;
            }
        }
        std::printf(
            "telemetry %ld (counter gaps %ld), status %ld, other %ld, armed %ld, "
            "failsafe %ld, highest failsafe cause %ld, modes",
            telemetry, bad_counter, status, other, armed, failsafe, max_cause);
        for (const int m : modes) std::printf(" %d", m);
        std::printf("\n");
        return telemetry > 0 ? 0 : 1;
    }
    std::fprintf(
        stderr,
        "usage: solar-target-can pack-command ARM MODE ROUTE SPEED COUNTER | decode FILE\n");
    return 2;
}
