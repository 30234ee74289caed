// Scenario files: JSON (nlohmann-json) into the world, car, camera, teacher and events.
#include "solar/host_sim/scenario.hpp"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace solar::host_sim {
namespace {

using nlohmann::json;
constexpr double kDeg = std::numbers::pi / 180.0;

struct ScenarioError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

[[noreturn]] void fail(const std::string& where, const std::string& what) {
    throw ScenarioError(where + ": " + what);
}

}  // namespace

std::filesystem::path photos_dir() {
    if (const char* env = std::getenv("SOLAR_PHOTOS_DIR"); env && *env) return env;
#ifdef SOLAR_PHOTOS_DIR
    return SOLAR_PHOTOS_DIR;
#else
    return "photos";
#endif
}

namespace {

// Named materials a scenario can use without defining them.
Material preset(const std::string& name) {
    Material m;
    if (name == "asphalt")
        m = {{78, 78, 82}, 10, 0.02, 1.0, 0.05, {}, 0.005};
    else if (name == "gravel")
        m = {{128, 122, 112}, 20, 0.025, 1.0, 0.08, {}, 0.005};
    else if (name == "grass")
        m = {{88, 128, 60}, 24, 0.05, 3.0, 0.0, {}, 0.005};
    else if (name == "dirt")
        m = {{120, 98, 74}, 18, 0.08, 1.0, 0.05, {}, 0.005};
    else if (name == "concrete")
        m = {{150, 148, 142}, 8, 0.06, 1.0, 0.02, {}, 0.005};
    else if (name == "sand")
        m = {{170, 155, 120}, 10, 0.1, 1.5, 0.0, {}, 0.005};
    else
        fail("material", "unknown material '" + name +
                             "' (asphalt, gravel, grass, dirt, concrete, sand, or define it)");
    return m;
}

Material read_material(const json& j, const std::string& where, const std::string& base_dir,
                       const std::vector<std::pair<std::string, Material>>& defined) {
    if (j.is_string()) {
        for (const auto& [n, m] : defined)
            if (n == j.get<std::string>()) return m;
        return preset(j.get<std::string>());
    }
    if (!j.is_object()) fail(where, "expected a material name or object");
    Material m = j.contains("base") ? preset(j.at("base").get<std::string>()) : Material{};
    if (j.contains("rgb")) m.rgb = j.at("rgb").get<std::array<double, 3>>();
    if (j.contains("luma")) {
        const double l = j.at("luma").get<double>();
        m.rgb = {l, l, l};
    }
    m.contrast = j.value("contrast", m.contrast);
    m.grain_m = j.value("grain_m", m.grain_m);
    m.streak = j.value("streak", m.streak);
    m.speckle = j.value("speckle", m.speckle);
    if (j.contains("image")) {
        const std::string name = j.at("image").get<std::string>();
        std::filesystem::path p = name;
        if (name.rfind("photo:", 0) == 0) {
            // One of the ground photographs the build fetches (boards/host_sim/photos).
            p = photos_dir() / name.substr(6);
            if (!std::filesystem::exists(p))
                fail(where, "photograph '" + name.substr(6) + "' not found in " +
                                photos_dir().string() +
                                " (the build fetches them: cmake --build --preset host --target "
                                "photos; or set SOLAR_PHOTOS_DIR)");
        }
        if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
        if (!std::filesystem::exists(p)) fail(where, "image file not found: " + p.string());
        m.image = p.string();
        m.image_m_per_px = j.value("image_m_per_px", m.image_m_per_px);
    }
    if (m.grain_m <= 0) fail(where, "grain_m must be > 0");
    return m;
}

// A world's sizes: segments up to 2 km, arcs of up to three turns, roads up to 20 km (400,000
// samples at 5 cm), within 100 km of the origin. Larger numbers are typing errors, and would
// overflow the sample counts.
constexpr double kMaxSegmentM = 2000, kMaxArcDeg = 1080, kMaxRoadM = 20000, kMaxCoordM = 1e5;

std::vector<Segment> read_segments(const json& j, const std::string& where) {
    std::vector<Segment> segs;
    double total_m = 0;
    for (const auto& s : j) {
        if (!s.is_array() || s.empty())
            fail(where, "a segment is [\"straight\", L] or [\"arc\", R, deg]");
        const std::string kind = s.at(0).get<std::string>();
        Segment seg;
        if (kind == "straight" && s.size() == 2) {
            seg.kind = Segment::Kind::kStraight;
            seg.length_m = s.at(1).get<double>();
            if (!(seg.length_m > 0 && seg.length_m <= kMaxSegmentM))
                fail(where, "straight length must be in (0, 2000] m");
            total_m += seg.length_m;
        } else if (kind == "arc" && s.size() == 3) {
            seg.kind = Segment::Kind::kArc;
            seg.radius_m = s.at(1).get<double>();
            const double deg = s.at(2).get<double>();
            seg.angle_rad = deg * kDeg;
            if (!(seg.radius_m > 0 && seg.radius_m <= kMaxSegmentM))
                fail(where, "arc radius must be in (0, 2000] m");
            if (!(std::abs(deg) <= kMaxArcDeg)) fail(where, "arc angle must be in -1080..1080 deg");
            total_m += std::abs(seg.angle_rad) * seg.radius_m;
        } else {
            fail(where, "unknown segment '" + s.dump() + "'");
        }
        segs.push_back(seg);
    }
    if (total_m > kMaxRoadM) fail(where, "a road must be at most 20 km long");
    return segs;
}

void read_roads(const json& jr, Scenario& sc) {
    if (!jr.is_array() || jr.empty()) fail("world.roads", "need at least one road");
    // Roads may start where another ends ("from"), so build them in dependency order.
    std::vector<bool> built(jr.size(), false);
    sc.roads.roads.resize(jr.size());
    for (std::size_t i = 0; i < jr.size(); ++i)
        sc.roads.roads[i].id = jr[i].at("id").get<std::string>();
    for (std::size_t pass = 0; pass < jr.size(); ++pass) {
        for (std::size_t i = 0; i < jr.size(); ++i) {
            if (built[i]) continue;
            const json& r = jr[i];
            const std::string where = "world.roads[" + r.at("id").get<std::string>() + "]";
            Pose2 start;
            if (r.contains("from")) {
                const int from = sc.roads.find(r.at("from").get<std::string>());
                if (from < 0) fail(where, "'from' names no road");
                if (!built[static_cast<std::size_t>(from)]) continue;
                const Road& f = sc.roads.roads[static_cast<std::size_t>(from)];
                start = f.pose_at(f.length_m());
            } else if (r.contains("start")) {
                const auto v = r.at("start").get<std::vector<double>>();
                if (v.size() != 3 || !(std::abs(v[0]) <= kMaxCoordM) ||
                    !(std::abs(v[1]) <= kMaxCoordM) || !(std::abs(v[2]) <= 3600))
                    fail(where, "start is [x_m, y_m, heading_deg], within 100 km of the origin");
                start = {v[0], v[1], v[2] * kDeg};
            }
            Road& road = sc.roads.roads[i];
            road.width_m = r.value("width_m", 1.0);
            if (!(road.width_m >= 0.3 && road.width_m <= 10))
                fail(where, "width_m must be 0.3..10");
            road.samples = sample_segments(start, read_segments(r.at("segments"), where));
            built[i] = true;
        }
    }
    for (std::size_t i = 0; i < jr.size(); ++i)
        if (!built[i]) fail("world.roads", "roads start from each other in a cycle");
    // Successors, and that each one starts where its predecessor ends.
    for (std::size_t i = 0; i < jr.size(); ++i) {
        Road& road = sc.roads.roads[i];
        if (!jr[i].contains("next")) continue;
        for (const auto& [label, id] : jr[i].at("next").items()) {
            const int n = sc.roads.find(id.get<std::string>());
            const std::string where = "world.roads[" + road.id + "].next." + label;
            if (n < 0) fail(where, "names no road");
            const Pose2 end = road.pose_at(road.length_m());
            const Pose2 begin = sc.roads.roads[static_cast<std::size_t>(n)].pose_at(0);
            const double gap = std::hypot(end.x_m - begin.x_m, end.y_m - begin.y_m);
            if (gap > 0.05)
                fail(where, "road '" + id.get<std::string>() + "' starts " + std::to_string(gap) +
                                " m from the end of '" + road.id + "'");
            if (std::abs(wrap_angle(end.heading_rad - begin.heading_rad)) > 2 * kDeg)
                fail(where, "heading jumps where '" + id.get<std::string>() + "' begins");
            road.next.emplace_back(label, n);
        }
    }
}

Obstacle read_obstacle(const json& j, const Scenario& sc, const std::string& where) {
    Obstacle o;
    const std::string kind = j.value("kind", std::string("cone"));
    if (kind == "cone") {
        o.kind = Obstacle::Kind::kCone;
        o.radius_m = 0.12;
        o.height_m = 0.30;
    } else if (kind == "box") {
        o.kind = Obstacle::Kind::kBox;
        o.radius_m = 0.2;
        o.height_m = 0.35;
    } else {
        fail(where, "kind must be cone or box");
    }
    o.radius_m = j.value("radius_m", o.radius_m);
    o.height_m = j.value("height_m", o.height_m);
    if (j.contains("at")) {
        const auto v = j.at("at").get<std::array<double, 2>>();
        o.x_m = v[0];
        o.y_m = v[1];
    } else {
        const int r = sc.roads.find(j.at("road").get<std::string>());
        if (r < 0) fail(where, "'road' names no road");
        const Road& road = sc.roads.roads[static_cast<std::size_t>(r)];
        const double s = j.at("s_m").get<double>();
        if (s < 0 || s > road.length_m()) fail(where, "s_m is beyond the road");
        const Pose2 p = road.pose_at(s);
        const double off = j.value("offset_m", 0.0);
        o.x_m = p.x_m - off * std::sin(p.heading_rad);
        o.y_m = p.y_m + off * std::cos(p.heading_rad);
    }
    return o;
}

// A whole number in [lo, hi] under `key` (or `fallback` when absent); a fraction, or a number
// beyond the range, is refused: converting it would be undefined behaviour (found by tests/fuzz).
long long whole(const json& obj, const char* key, long long fallback, long long lo, long long hi,
                const std::string& where) {
    if (!obj.contains(key)) return fallback;
    const json& v = obj.at(key);
    if (v.is_number_unsigned() &&
        v.get<unsigned long long>() <= static_cast<unsigned long long>(hi))
        return static_cast<long long>(v.get<unsigned long long>());
    if (v.is_number_integer() && !v.is_number_unsigned() && v.get<long long>() >= lo &&
        v.get<long long>() <= hi)
        return v.get<long long>();
    fail(where, "must be a whole number in " + std::to_string(lo) + ".." + std::to_string(hi));
}

Scenario parse(const json& j, const std::string& base_dir) {
    Scenario sc;
    sc.name = j.value("name", std::string("unnamed"));
    sc.description = j.value("description", std::string());
    sc.kind = j.value("kind", std::string());
    if (!sc.kind.empty() && sc.kind != "road" && sc.kind != "texture" && sc.kind != "split" &&
        sc.kind != "obstacle" && sc.kind != "person" && sc.kind != "lighting")
        fail("kind", "must be road, texture, split, obstacle, person or lighting");
    sc.seed = static_cast<unsigned long long>(
        whole(j, "seed", 1, 0, std::numeric_limits<long long>::max(), "seed"));
    sc.duration_s = j.value("duration_s", 60.0);
    const json& w = j.at("world");
    if (w.contains("materials"))
        for (const auto& [name, m] : w.at("materials").items())
            sc.materials.emplace_back(
                name, read_material(m, "world.materials." + name, base_dir, sc.materials));
    sc.road_material =
        read_material(w.value("road", json("asphalt")), "world.road", base_dir, sc.materials);
    sc.verge_material =
        read_material(w.value("verge", json("grass")), "world.verge", base_dir, sc.materials);
    read_roads(w.at("roads"), sc);
    sc.open_area = w.value("open_area", false);
    if (w.contains("patches"))
        for (const auto& p : w.at("patches")) {
            Patch patch;
            patch.material =
                read_material(p.at("material"), "world.patches", base_dir, sc.materials);
            const auto c = p.at("center").get<std::array<double, 2>>();
            const auto size = p.at("size").get<std::array<double, 2>>();
            patch.x_m = c[0], patch.y_m = c[1], patch.w_m = size[0], patch.h_m = size[1];
            sc.patches.push_back(patch);
        }
    if (w.contains("obstacles"))
        for (std::size_t i = 0; i < w.at("obstacles").size(); ++i)
            sc.obstacles.push_back(read_obstacle(w.at("obstacles")[i], sc,
                                                 "world.obstacles[" + std::to_string(i) + "]"));
    if (w.contains("person")) {
        const json& p = w.at("person");
        PersonSpec ps;
        ps.path = p.at("path").get<std::vector<std::array<double, 2>>>();
        if (ps.path.size() < 2) fail("world.person.path", "needs at least 2 points");
        ps.speed_mps = p.value("speed_mps", ps.speed_mps);
        sc.person = ps;
    }
    if (w.contains("lighting")) {
        const json& l = w.at("lighting");
        sc.lighting.gain = l.value("gain", 1.0);
        sc.lighting.drift_amplitude = l.value("drift_amplitude", 0.0);
        sc.lighting.drift_period_s = l.value("drift_period_s", 40.0);
        if (l.contains("shadow_bands")) {
            const json& b = l.at("shadow_bands");
            sc.lighting.shadows.direction_rad = b.value("direction_deg", 30.0) * kDeg;
            sc.lighting.shadows.period_m = b.value("period_m", 5.0);
            sc.lighting.shadows.width_m = b.value("width_m", 1.5);
            sc.lighting.shadows.darkness = b.value("darkness", 0.4);
        }
    }
    if (j.contains("car")) {
        const json& c = j.at("car");
        CarSpec& car = sc.car;
        car.wheelbase_m = c.value("wheelbase_m", car.wheelbase_m);
        car.width_m = c.value("width_m", car.width_m);
        car.steer_limit_rad = c.value("steer_limit_rad", car.steer_limit_rad);
        car.steer_rate_radps = c.value("steer_rate_radps", car.steer_rate_radps);
        car.servo_lag_s = c.value("servo_lag_s", car.servo_lag_s);
        car.max_speed_mps = c.value("max_speed_mps", car.max_speed_mps);
        car.speed_tau_s = c.value("speed_tau_s", car.speed_tau_s);
        if (c.contains("start")) {
            const auto v = c.at("start").get<std::vector<double>>();
            if (v.size() != 3) fail("car.start", "is [x_m, y_m, heading_deg]");
            car.start = Pose2{v[0], v[1], v[2] * kDeg};
        }
        if (!(car.wheelbase_m > 0) || !(car.steer_limit_rad > 0 && car.steer_limit_rad < 1.2))
            fail("car", "wheelbase_m must be > 0 and steer_limit_rad in (0, 1.2)");
    }
    if (j.contains("camera")) {
        const json& c = j.at("camera");
        CameraSpec& cam = sc.camera;
        cam.width = static_cast<int>(whole(c, "width", cam.width, 16, 1920, "camera.width"));
        cam.height = static_cast<int>(whole(c, "height", cam.height, 12, 1080, "camera.height"));
        cam.height_m = c.value("height_m", cam.height_m);
        cam.pitch_rad = c.value("pitch_deg", cam.pitch_rad / kDeg) * kDeg;
        cam.hfov_rad = c.value("hfov_deg", cam.hfov_rad / kDeg) * kDeg;
        cam.fps = c.value("fps", cam.fps);
        cam.rgb = c.value("format", std::string("luma")) == "rgb";
        cam.noise_sigma = c.value("noise_sigma", cam.noise_sigma);
        cam.max_range_m = c.value("max_range_m", cam.max_range_m);
        const std::string filter = c.value("filter", std::string("area"));
        if (filter == "area")
            cam.filter = CameraSpec::Filter::kArea;
        else if (filter == "point")
            cam.filter = CameraSpec::Filter::kPoint;
        else
            fail("camera.filter", "must be \"area\" or \"point\"");
        if (!(cam.max_range_m > 1)) fail("camera.max_range_m", "must be > 1");
        if (cam.width < 16 || cam.width > 1920 || cam.height < 12 || cam.height > 1080)
            fail("camera", "width x height must be 16x12 .. 1920x1080");
        if (!(cam.fps > 0 && cam.fps <= 240)) fail("camera.fps", "must be in (0, 240]");
        if (!(cam.hfov_rad > 0.1 && cam.hfov_rad < 3.0)) fail("camera.hfov_deg", "must be 6..170");
    }
    if (j.contains("teacher")) {
        const json& t = j.at("teacher");
        TeacherSpec& ts = sc.teacher;
        const std::string mode = t.value("mode", std::string("drive"));
        if (mode == "drive")
            ts.mode = TeacherSpec::Mode::kDrive;
        else if (mode == "safety")
            ts.mode = TeacherSpec::Mode::kSafety;
        else if (mode == "follow")
            ts.mode = TeacherSpec::Mode::kFollow;
        else
            fail("teacher.mode", "must be drive, safety or follow");
        ts.speed_mps = t.value("speed_mps", ts.speed_mps);
        ts.lookahead_m = t.value("lookahead_m", ts.lookahead_m);
        ts.reaction_s = t.value("reaction_s", ts.reaction_s);
        ts.steer_noise_rad = t.value("steer_noise_rad", ts.steer_noise_rad);
        ts.follow_m = t.value("follow_m", ts.follow_m);
        ts.follow_band_m = t.value("follow_band_m", ts.follow_band_m);
        ts.hand_over_s = t.value("hand_over_s", ts.hand_over_s);
        if (t.contains("route") && t.at("route").is_array())
            ts.route = t.at("route").get<std::vector<std::string>>();
        if (ts.mode == TeacherSpec::Mode::kFollow && !sc.person)
            fail("teacher.mode", "follow needs world.person");
    }
    if (j.contains("events"))
        for (std::size_t i = 0; i < j.at("events").size(); ++i) {
            const json& e = j.at("events")[i];
            Event ev;
            const std::string where = "events[" + std::to_string(i) + "]";
            if (e.contains("after_hand_over_s") == e.contains("at_s"))
                fail(where, "needs exactly one of at_s and after_hand_over_s");
            ev.after_hand_over = e.contains("after_hand_over_s");
            ev.at_s = e.at(ev.after_hand_over ? "after_hand_over_s" : "at_s").get<double>();
            if (ev.after_hand_over && e.contains("obstacle"))
                fail(where, "obstacles appear at at_s only");
            if (e.contains("lighting_gain")) ev.lighting_gain = e.at("lighting_gain").get<double>();
            if (e.contains("obstacle")) {
                Obstacle o =
                    read_obstacle(e.at("obstacle"), sc, "events[" + std::to_string(i) + "]");
                o.appear_s = ev.at_s;
                sc.obstacles.push_back(o);
            }
            sc.events.push_back(ev);
        }
    return sc;
}

}  // namespace

std::optional<Scenario> parse_scenario(const std::string& text, const std::string& base_dir,
                                       std::string& error) {
    try {
        return parse(json::parse(text), base_dir);
    } catch (const ScenarioError& e) {
        error = e.what();
    } catch (const json::exception& e) {
        error = e.what();
    }
    return std::nullopt;
}

std::optional<Scenario> load_scenario(const std::string& path, std::string& error) {
    std::ifstream in(path);
    if (!in) {
        error = path + ": cannot open";
        return std::nullopt;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    auto sc = parse_scenario(ss.str(), std::filesystem::path(path).parent_path().string(), error);
    if (!sc) error = path + ": " + error;
    return sc;
}

std::string scenario_dir() {
    return SOLAR_HOST_SIM_SCENARIO_DIR;
}

std::string resolve_scenario(const std::string& name_or_path) {
    if (std::filesystem::exists(name_or_path)) return name_or_path;
    return scenario_dir() + "/" + name_or_path + ".json";
}

}  // namespace solar::host_sim
