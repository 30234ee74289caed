// A scenario: the world, the car, the camera, the teacher and timed events, read from JSON.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "solar/host_sim/road.hpp"

namespace solar::host_sim {

// Ground appearance: a base colour modulated by procedural texture, or an image tiled over
// the ground (`image`, metres per image pixel in `image_m_per_px`).
struct Material {
    std::array<double, 3> rgb{110, 110, 110};  // mean colour, 0..255
    double contrast = 20;                      // texture amplitude, grey levels
    double grain_m = 0.04;                     // feature size of the texture
    double streak = 1.0;                       // > 1 stretches the texture (grass blades)
    double speckle = 0.0;                      // share of bright/dark stones (gravel)
    std::string image;                         // optional PNG/JPEG file
    double image_m_per_px = 0.005;
};

struct Patch {  // a rectangle of another verge material
    Material material;
    double x_m = 0, y_m = 0, w_m = 1, h_m = 1;
};

struct Obstacle {
    enum class Kind { kCone, kBox } kind = Kind::kCone;
    double x_m = 0, y_m = 0;
    double radius_m = 0.12;
    double height_m = 0.3;
    double appear_s = 0;  // present from this time on
    // The car's centre closer than radius_m + kCarReachM to the obstacle's is a collision.
    static constexpr double kCarReachM = 0.15;
};

struct PersonSpec {
    std::vector<std::array<double, 2>> path;  // walked in order, then back to the start
    double speed_mps = 1.0;
    double radius_m = 0.25;
    double height_m = 1.7;
};

struct ShadowBands {
    double direction_rad = 0.5;
    double period_m = 5;
    double width_m = 1.5;
    double darkness = 0;  // 0 = none, 0.5 = half as bright
};

struct Lighting {
    double gain = 1.0;
    double drift_amplitude = 0.0;  // relative, slow sinusoidal drift of the exposure
    double drift_period_s = 40;
    ShadowBands shadows;
};

struct CarSpec {
    double wheelbase_m = 0.26;
    double width_m = 0.19;
    double length_m = 0.40;
    double steer_limit_rad = 0.4;
    double steer_rate_radps = 4.0;
    double servo_lag_s = 0.05;
    double max_speed_mps = 3.0;
    double speed_tau_s = 0.3;
    std::optional<Pose2> start;  // default: start of the first road
};

struct CameraSpec {
    int width = 160;
    int height = 120;
    double height_m = 0.2;
    double pitch_rad = 20.0 * 3.14159265358979323846 / 180.0;
    double hfov_rad = 90.0 * 3.14159265358979323846 / 180.0;
    double fps = 30;
    bool rgb = false;
    double noise_sigma = 2.0;  // grey levels
    double max_range_m = 25;
    // How the ground is sampled: kArea, as a lens and sensor do (each pixel's footprint,
    // mipmapped textures); kPoint, the first renderer's one sample per pixel of a map baked
    // at 2 cm (kept for the shipped five scenarios until the learner holds up on kArea).
    enum class Filter { kArea, kPoint } filter = Filter::kArea;
};

struct TeacherSpec {
    enum class Mode { kDrive, kSafety, kFollow } mode = Mode::kDrive;
    double speed_mps = 1.5;
    double lat_accel_mps2 = 2.0;  // slows down in curves
    double lookahead_m = 0.7;
    double reaction_s = 0.1;
    double steer_noise_rad = 0.02;
    double noise_tau_s = 0.5;
    std::vector<std::string> route;  // labels taken at successive forks; empty = random
    double follow_m = 1.5;           // person following distance
    double follow_band_m = 0.5;
    // Teach, then hand over (< 0: never): the mode switch starts at "disarmed", moves to
    // "teach" after 0.3 s and to "auto" at hand_over_s; from then on the teacher is the
    // safety driver (it takes over when the car is about to leave the road, hit an obstacle
    // or lose the person, and hands back once calm).
    double hand_over_s = -1;
};

struct Event {
    double at_s = 0;               // simulated time, or seconds after the hand-over (below)
    bool after_hand_over = false;  // "after_hand_over_s": while the car drives itself
    std::optional<double> lighting_gain;
    std::optional<Obstacle> obstacle;  // appears at at_s
};

struct Scenario {
    std::string name;
    std::string description;
    // What the track tests, for the thresholds a report holds it to: road, texture, split,
    // obstacle, person, lighting (empty: judged by its name, as the shipped five).
    std::string kind;
    unsigned long long seed = 1;
    double duration_s = 60;
    RoadNetwork roads;
    bool open_area = false;  // everything is drivable ground (person following)
    Material road_material;
    Material verge_material;
    std::vector<std::pair<std::string, Material>> materials;
    std::vector<Patch> patches;
    std::vector<Obstacle> obstacles;
    std::optional<PersonSpec> person;
    Lighting lighting;
    CarSpec car;
    CameraSpec camera;
    TeacherSpec teacher;
    std::vector<Event> events;
};

// Reads a scenario file; on failure returns nullopt and sets `error` to a message naming
// the file, the field and what is wrong. Relative image paths are taken from the file's folder.
[[nodiscard]] std::optional<Scenario> load_scenario(const std::string& path, std::string& error);
[[nodiscard]] std::optional<Scenario> parse_scenario(const std::string& json_text,
                                                     const std::string& base_dir,
                                                     std::string& error);

// Where "photo:NAME/FILE" images are: $SOLAR_PHOTOS_DIR, else the build's photos folder
// (boards/host_sim/photos/fetch-photos.sh fills it from Debian packages).
[[nodiscard]] std::filesystem::path photos_dir();

// The folder of the shipped scenarios (set at build time), and a shipped scenario by name.
[[nodiscard]] std::string scenario_dir();
[[nodiscard]] std::string resolve_scenario(const std::string& name_or_path);

}  // namespace solar::host_sim
