// `solar bench peers --out DIR`: the drive app's learner against what a car builder would use
// instead (issue [8]), on one steering dataset (dataset.hpp), in one run: qHebb/SOLAR online as
// the car runs it, ridge regression, OpenCV ml's random forest, k nearest neighbours and
// multilayer perceptron on the same features, and a DonkeyCar-style CNN (cnn_peer.hpp) trained
// offline and online. Writes report.json, report.md, cost.png and accuracy.png.
#include "peers_cmd.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/ml.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "../bench/roofline.hpp"
#include "car_learner.hpp"
#include "channels_cmd.hpp"
#include "cnn_peer.hpp"
#include "dataset.hpp"
#include "log_reader.hpp"
#include "machine.hpp"
#include "peers_score.hpp"
#include "plot/plot.hpp"
#include "progress.hpp"

namespace solar::cli {
namespace {

namespace cfg = solar::drive::config;
namespace dl = solar::drive::log;
using Clock = std::chrono::steady_clock;

drive::Brain g_peers_brain;  // static storage, as on the car

double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// ---- The dataset in memory ----------------------------------------------------------------

struct Sample {
    std::string scenario;
    bool train = false;
    float steer = 0, throttle = 0;  // the person's sticks
    int kind = 0;                   // 0 unimodal, 1 fork ahead, 2 obstacle ahead
    int count = 0;
    std::array<float, 3> valid{};
    int log = 0;  // the dataset's log it comes from (its index in the manifest)
};

struct Data {
    int width = 0, height = 0, roi_top_row = 0;
    std::vector<Sample> samples;
    std::vector<std::uint8_t> rgb;  // every frame, width × height × 3 bytes each
    Eigen::MatrixXf x;              // the features, one row per sample
    std::vector<std::size_t> train, test;
    [[nodiscard]] const std::uint8_t* image(std::size_t i) const {
        return rgb.data() + i * static_cast<std::size_t>(width * height * 3);
    }
    [[nodiscard]] features::ImageView view(std::size_t i) const {
        return {image(i), width, height, width * 3, 3};
    }
};

// What the peers read: the drive features' cells before their channel coding (luma, excess
// green, red-blue on the 32 × 16 grid: the values qHebb's 10,752 channels encode).
constexpr int kCells = cfg::Features::kCells;
constexpr int kDense = 3 * kCells;

cfg::Features g_features;  // 10752-input code plus the grids: static storage

bool load(const std::string& dir, const nlohmann::json& manifest, Data& d, bool progress,
          std::string& error) {
    std::size_t total = 0;
    for (const auto& l : manifest["logs"]) total += l["frames"].get<std::size_t>();
    std::vector<float> rows;
    rows.reserve(total * kDense);
    Progress bar("reading the dataset", total, progress);
    int log = -1;
    for (const auto& l : manifest["logs"]) {
        ++log;
        const std::string stem =
            (std::filesystem::path(dir) / l["log"].get<std::string>()).string();
        const bool train = l["role"] == "train";
        const std::string scenario = l["scenario"];
        bool last_kept = false;
        DriveLogInfo info;
        const auto on_step = [&](const features::ImageView* frame, const dl::StepEntry& s) {
            last_kept = false;
            if (!frame || !(s.flags & 1)) return;  // the dataset is the person's lessons
            if (d.width == 0) d.width = frame->width, d.height = frame->height;
            if (frame->width != d.width || frame->height != d.height || frame->channels != 3)
                return;
            if (!g_features.compute(*frame, info.roi_top_row)) return;
            d.roi_top_row = info.roi_top_row;
            for (int y = 0; y < frame->height; ++y) {
                const std::uint8_t* row =
                    frame->data + static_cast<std::ptrdiff_t>(y) * frame->stride_bytes;
                d.rgb.insert(d.rgb.end(), row, row + frame->width * 3);
            }
            for (const auto* g : {&g_features.grid, &g_features.excess_green, &g_features.red_blue})
                rows.insert(rows.end(), g->begin(), g->end());
            d.samples.push_back({scenario, train, s.stick_steer, s.stick_throttle, 0, 0, {}, log});
            last_kept = true;
            bar.tick(d.samples.size());
        };
        const auto on_segment = [&](const dl::SegmentEntry& g) {
            if (!last_kept) return;
            Sample& s = d.samples.back();
            s.kind = g.kind, s.count = g.count;
            s.valid = g.valid_steer;
        };
        if (!walk_drive_log(stem, false, on_step, info, error, on_segment)) return false;
    }
    if (d.samples.empty()) {
        error = "the dataset in " + dir + " has no lessons";
        return false;
    }
    d.x = Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        rows.data(), static_cast<Eigen::Index>(d.samples.size()), kDense);
    for (std::size_t i = 0; i < d.samples.size(); ++i)
        (d.samples[i].train ? d.train : d.test).push_back(i);
    return true;
}

// ---- Scoring --------------------------------------------------------------------------

// The protocol: per scenario, every method learns from its training log alone (the online
// ones in one pass, in the order the person drove) and is then tested on its test log, as a
// car taught on a track then drives it; the scores pool the test frames of every scenario.
struct Split {
    std::string scenario;
    std::vector<std::size_t> train, test;  // sample indices, in log order
};
std::vector<Split> splits_of(const Data& d) {
    std::vector<Split> out;
    for (std::size_t i = 0; i < d.samples.size(); ++i) {
        const Sample& s = d.samples[i];
        auto it = std::find_if(out.begin(), out.end(),
                               [&](const Split& sp) { return sp.scenario == s.scenario; });
        if (it == out.end()) it = out.insert(out.end(), Split{s.scenario, {}, {}});
        (s.train ? it->train : it->test).push_back(i);
    }
    return out;
}

struct Method {
    std::string name, kind;  // kind: "online" (one pass, learning as it drives) or "batch"
    bool present = true;
    std::string absent_why;
    double train_s = 0;    // all of its training, every scenario
    double predict_s = 0;  // all of its test predictions
    double train_per_sample_us = 0;
    double predict_us = 0;        // per test frame (prediction alone: features precomputed)
    double frame_us = 0;          // online: per training frame, features, prediction, update
    std::size_t model_bytes = 0;  // the largest of its per-scenario models
    nlohmann::json params = nlohmann::json::object();
    std::vector<float> pred;  // per sample (test samples only)
    Score score;              // every scenario's test frames pooled
    // Bootstrapped over the test's passes (none without multimodal frames): the interval of
    // score.multimodal_valid, and of qHebb's share minus this method's on the same draws.
    std::optional<Interval> valid_interval, qhebb_lead;
    std::vector<std::pair<std::string, Score>> scenarios;  // each scenario's test frames alone
};

std::vector<ScoredFrame> scored_frames(const Data& d, const std::vector<std::size_t>& test) {
    std::vector<ScoredFrame> frames;
    for (const std::size_t i : test) {
        const Sample& s = d.samples[i];
        frames.push_back({s.steer, s.kind, s.count, s.valid, s.log});
    }
    return frames;
}
// The method's scores on the given test frames.
Score score_of(const Data& d, const Method& m, const std::vector<std::size_t>& test) {
    std::vector<float> preds;
    for (const std::size_t i : test) preds.push_back(m.pred[i]);
    return cli::score(scored_frames(d, test), preds);
}
void score(const Data& d, const std::vector<Split>& splits, Method& m) {
    m.score = score_of(d, m, d.test);
    m.scenarios.clear();
    for (const Split& sp : splits) m.scenarios.emplace_back(sp.scenario, score_of(d, m, sp.test));
}

// ---- The methods --------------------------------------------------------------------

struct Options {
    std::string out, dataset;
    bool tiny = false, progress = true;
    int epochs = 5, batch = 64;
    std::vector<std::size_t> curve{1000, 10000, 100000};
    double curve_budget_s = 60;  // a cost-curve point predicted to take longer is extrapolated
    std::uint64_t seed = 1;
};

// The samples' steering as a column, their features as rows.
Eigen::VectorXf steer_of(const Data& d, const std::vector<std::size_t>& idx) {
    Eigen::VectorXf y(static_cast<Eigen::Index>(idx.size()));
    for (std::size_t i = 0; i < idx.size(); ++i)
        y(static_cast<Eigen::Index>(i)) = d.samples[idx[i]].steer;
    return y;
}
Eigen::MatrixXf rows_of(const Data& d, const std::vector<std::size_t>& idx) {
    Eigen::MatrixXf x(static_cast<Eigen::Index>(idx.size()), kDense);
    for (std::size_t i = 0; i < idx.size(); ++i)
        x.row(static_cast<Eigen::Index>(i)) = d.x.row(static_cast<Eigen::Index>(idx[i]));
    return x;
}
// n training indices, the train set repeated as often as n needs (the cost curve's sizes).
std::vector<std::size_t> cycled(const std::vector<std::size_t>& train, std::size_t n) {
    std::vector<std::size_t> idx(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = train[i % train.size()];
    return idx;
}

// Standardisation by the training rows' mean and deviation (ridge, kNN and the MLP read it).
struct Standard {
    Eigen::RowVectorXf mean, inv_sd;
    explicit Standard(const Eigen::MatrixXf& x)
        : mean(x.colwise().mean()),
          inv_sd(((x.rowwise() - mean).array().square().colwise().mean().sqrt() + 1e-3f)
                     .inverse()
                     .matrix()) {}
    [[nodiscard]] Eigen::MatrixXf operator()(const Eigen::MatrixXf& x) const {
        return ((x.rowwise() - mean).array().rowwise() * inv_sd.array()).matrix();
    }
};

// The last fifth of a training log validates a peer's hyper-parameter, the rest fits it (a
// contiguous stretch: neighbouring frames at 30 a second are near copies of each other).
void split(const std::vector<std::size_t>& train, std::vector<std::size_t>& fit,
           std::vector<std::size_t>& val) {
    const std::size_t cut = train.size() - train.size() / 5;
    fit.assign(train.begin(), train.begin() + static_cast<std::ptrdiff_t>(cut));
    val.assign(train.begin() + static_cast<std::ptrdiff_t>(cut), train.end());
}

double rmse(const Eigen::VectorXf& p, const Eigen::VectorXf& y) {
    return std::sqrt(static_cast<double>((p - y).squaredNorm()) /
                     static_cast<double>(std::max<Eigen::Index>(1, y.size())));
}

// Predicts every test frame of the split with `one` (a sample index -> steering), timed.
void predict_each(const Split& sp, Method& m, const std::function<float(std::size_t)>& one) {
    const auto t0 = Clock::now();
    for (const std::size_t i : sp.test) m.pred[i] = std::clamp(one(i), -1.f, 1.f);
    m.predict_s += seconds_since(t0);
}

// Ridge regression with a bias: (XᵀX + λI) w = Xᵀy in double, λ chosen on the validation part.
struct Ridge {
    Eigen::VectorXd w;
    double bias = 0;
    void fit(const Eigen::MatrixXf& xs, const Eigen::VectorXf& y, double lambda) {
        const Eigen::MatrixXd x = xs.cast<double>();
        const double ym = y.cast<double>().mean();
        Eigen::MatrixXd g = x.transpose() * x;
        g.diagonal().array() += lambda;
        w = g.ldlt().solve(x.transpose() * (y.cast<double>().array() - ym).matrix());
        bias = ym;
    }
    [[nodiscard]] Eigen::VectorXf predict(const Eigen::MatrixXf& xs) const {
        return ((xs.cast<double>() * w).array() + bias).cast<float>().matrix();
    }
};

void run_ridge(const Data& d, const Split& sp, Method& m) {
    std::vector<std::size_t> fit, val;
    split(sp.train, fit, val);
    const Standard st(rows_of(d, fit));
    const Eigen::MatrixXf xf = st(rows_of(d, fit)), xv = st(rows_of(d, val));
    const Eigen::VectorXf yf = steer_of(d, fit), yv = steer_of(d, val);
    double best = std::numeric_limits<double>::infinity(), lambda = 1;
    for (const double l : {1.0, 10.0, 100.0, 1000.0, 10000.0}) {
        Ridge r;
        r.fit(xf, yf, l);
        const double e = rmse(r.predict(xv), yv);
        if (e < best) best = e, lambda = l;
    }
    const auto t0 = Clock::now();
    const Standard all(rows_of(d, sp.train));
    Ridge r;
    r.fit(all(rows_of(d, sp.train)), steer_of(d, sp.train), lambda);
    m.train_s += seconds_since(t0);
    predict_each(sp, m, [&](std::size_t i) {
        return r.predict(all(d.x.row(static_cast<Eigen::Index>(i))))(0);
    });
    m.params["lambda_" + sp.scenario] = lambda;
    m.model_bytes =
        std::max(m.model_bytes, static_cast<std::size_t>(3 * kDense + 1) * sizeof(float));
}

cv::Mat as_cv(const Eigen::MatrixXf& x) {
    cv::Mat m(static_cast<int>(x.rows()), static_cast<int>(x.cols()), CV_32F);
    for (int i = 0; i < m.rows; ++i)
        for (int j = 0; j < m.cols; ++j) m.at<float>(i, j) = x(i, j);
    return m;
}
cv::Mat as_cv(const Eigen::VectorXf& y) {
    cv::Mat m(static_cast<int>(y.size()), 1, CV_32F);
    for (int i = 0; i < m.rows; ++i) m.at<float>(i) = y(i);
    return m;
}
cv::Mat row_cv(const Data& d, std::size_t i, const Standard* st = nullptr) {
    const Eigen::MatrixXf r = d.x.row(static_cast<Eigen::Index>(i));
    return as_cv(st ? (*st)(r) : r);
}

// OpenCV's random forest: 50 trees to depth 12, √d features tried per split (its default).
cv::Ptr<cv::ml::RTrees> forest() {
    auto rt = cv::ml::RTrees::create();
    rt->setMaxDepth(12);
    rt->setMinSampleCount(5);
    rt->setRegressionAccuracy(0);
    rt->setActiveVarCount(0);
    rt->setTermCriteria({cv::TermCriteria::MAX_ITER, 50, 0});
    return rt;
}
void run_forest(const Data& d, const Split& sp, Method& m) {
    auto rt = forest();
    const auto t0 = Clock::now();
    rt->train(cv::ml::TrainData::create(as_cv(rows_of(d, sp.train)), cv::ml::ROW_SAMPLE,
                                        as_cv(steer_of(d, sp.train))));
    m.train_s += seconds_since(t0);
    predict_each(sp, m, [&](std::size_t i) { return rt->predict(row_cv(d, i)); });
    m.model_bytes =
        std::max(m.model_bytes, rt->getNodes().size() * sizeof(cv::ml::DTrees::Node) +
                                    rt->getSplits().size() * sizeof(cv::ml::DTrees::Split));
    m.params = {{"trees", 50}, {"max_depth", 12}, {"min_sample_count", 5}};
}

// OpenCV's k nearest neighbours (brute force, the mean of the k responses), k on validation.
cv::Ptr<cv::ml::KNearest> neighbours(int k) {
    auto kn = cv::ml::KNearest::create();
    kn->setIsClassifier(false);
    kn->setAlgorithmType(cv::ml::KNearest::BRUTE_FORCE);
    kn->setDefaultK(k);
    return kn;
}
void run_knn(const Data& d, const Split& sp, Method& m) {
    std::vector<std::size_t> fit, val;
    split(sp.train, fit, val);
    const Standard st(rows_of(d, fit));
    auto kn = neighbours(1);
    kn->train(cv::ml::TrainData::create(as_cv(st(rows_of(d, fit))), cv::ml::ROW_SAMPLE,
                                        as_cv(steer_of(d, fit))));
    const std::array<int, 4> ks{1, 3, 5, 10};
    cv::Mat res, neigh, dist;
    kn->findNearest(as_cv(st(rows_of(d, val))), ks.back(), res, neigh, dist);
    const Eigen::VectorXf yv = steer_of(d, val);
    int k_best = 1;
    double best = std::numeric_limits<double>::infinity();
    for (const int k : ks) {
        Eigen::VectorXf p(yv.size());
        for (int i = 0; i < neigh.rows; ++i) {
            float sum = 0;
            for (int j = 0; j < k; ++j) sum += neigh.at<float>(i, j);
            p(i) = sum / static_cast<float>(k);
        }
        const double e = rmse(p, yv);
        if (e < best) best = e, k_best = k;
    }
    const Standard all(rows_of(d, sp.train));
    const auto t0 = Clock::now();
    kn = neighbours(k_best);
    kn->train(cv::ml::TrainData::create(as_cv(all(rows_of(d, sp.train))), cv::ml::ROW_SAMPLE,
                                        as_cv(steer_of(d, sp.train))));
    m.train_s += seconds_since(t0);
    predict_each(sp, m, [&](std::size_t i) {
        cv::Mat r;
        kn->findNearest(row_cv(d, i, &all), k_best, r);
        return r.at<float>(0);
    });
    m.model_bytes = std::max(m.model_bytes, sp.train.size() * (kDense + 1) * sizeof(float));
    m.params["k_" + sp.scenario] = k_best;
}

// OpenCV's multilayer perceptron: d-64-1, symmetric sigmoid, RPROP for 300 iterations.
cv::Ptr<cv::ml::ANN_MLP> perceptron() {
    auto mlp = cv::ml::ANN_MLP::create();
    mlp->setLayerSizes(cv::Mat(std::vector<int>{kDense, 64, 1}));
    mlp->setActivationFunction(cv::ml::ANN_MLP::SIGMOID_SYM, 1, 1);
    mlp->setTrainMethod(cv::ml::ANN_MLP::RPROP);
    mlp->setTermCriteria({cv::TermCriteria::MAX_ITER + cv::TermCriteria::EPS, 300, 1e-6});
    return mlp;
}
void run_mlp(const Data& d, const Split& sp, Method& m) {
    const Standard all(rows_of(d, sp.train));
    auto mlp = perceptron();
    const auto t0 = Clock::now();
    mlp->train(cv::ml::TrainData::create(as_cv(all(rows_of(d, sp.train))), cv::ml::ROW_SAMPLE,
                                         as_cv(steer_of(d, sp.train))));
    m.train_s += seconds_since(t0);
    predict_each(sp, m, [&](std::size_t i) {
        cv::Mat out;
        mlp->predict(row_cv(d, i, &all), out);
        return out.at<float>(0);
    });
    std::size_t w = 0;
    for (int l = 1; l < 3; ++l) w += mlp->getWeights(l).total();
    m.model_bytes = std::max(m.model_bytes, w * sizeof(double));
    m.params = {{"layers", {kDense, 64, 1}},
                {"activation", "sigmoid_sym"},
                {"train", "rprop"},
                {"iterations", 300}};
}

// qHebb/SOLAR as the car runs it: on each training frame the features, the car's prediction
// (steering, throttle, self-assessment), then the lesson (both learners and the regression);
// the test frames are predicted only. Returns the car learner for the bandwidth figure.
struct QhebbParts {
    double features_s = 0, predict_s = 0, lesson_s = 0, test_features_s = 0;
    std::size_t frames = 0, test_frames = 0;
};
void run_qhebb(const Data& d, const Split& sp, Method& m, QhebbParts& parts, CarLearner& car,
               bool progress) {
    car.forget();
    Progress bar("qhebb " + sp.scenario, sp.train.size(), progress);
    for (std::size_t n = 0; n < sp.train.size(); ++n) {
        const std::size_t i = sp.train[n];
        const auto t0 = Clock::now();
        const bool seen = car.see(d.view(i), d.roi_top_row);
        const auto t1 = Clock::now();
        if (seen) (void)car.drive();
        const auto t2 = Clock::now();
        if (seen) car.learn(d.samples[i].steer, d.samples[i].throttle);
        const auto t3 = Clock::now();
        parts.features_s += std::chrono::duration<double>(t1 - t0).count();
        parts.predict_s += std::chrono::duration<double>(t2 - t1).count();
        parts.lesson_s += std::chrono::duration<double>(t3 - t2).count();
        bar.tick(n + 1);
    }
    parts.frames += sp.train.size();
    for (const std::size_t i : sp.test) {
        const auto t0 = Clock::now();
        const bool seen = car.see(d.view(i), d.roi_top_row);
        const auto t1 = Clock::now();
        const std::optional<float> p = seen ? car.drive() : std::nullopt;
        m.predict_s += seconds_since(t1);
        parts.test_features_s += std::chrono::duration<double>(t1 - t0).count();
        m.pred[i] = p.value_or(0.f);
    }
    parts.test_frames += sp.test.size();
}

// The steering update against the bandwidth reference, as solar-bench-drive's BM_LessonSteer:
// the car's last input, the bytes the update touches, STREAM's triad over the learner's size.
// Like the triad (the best of its passes, as STREAM reports it) the update is timed one call at
// a time and the best call counts; the mean over the calls is reported beside it.
double update_bandwidth_ratio(CarLearner& car, nlohmann::json& params) {
    const channels::Encoder<channels::Cos2Basis, cfg::SteerLayout> enc(
        cfg::SteerLayout(cfg::kSteerLo, cfg::kSteerHi));
    const auto u = learn::output_from<float, cfg::kSteerChannels>(enc.encode(0.1f));
    const auto& v = car.brain().features.input;
    const double bytes = bench::qhebb_update_traffic<cfg::kSteerChannels, float>(v, u).bytes();
    constexpr int kUpdates = 300;
    bench::CallTimes times;
    for (int i = 0; i < kUpdates; ++i) times.time([&] { car.brain().steer.update(v, u); });
    const double achieved = times.best_gbps(bytes);
    const double triad = bench::stream_gbps(bench::Stream::kTriad, sizeof(cfg::SteerLearner));
    params["update_touched_bytes"] = bytes;
    params["update_achieved_GBps"] = achieved;
    params["update_mean_GBps"] = times.mean_gbps(bytes);
    params["triad_GBps"] = triad;
    return achieved / triad;
}

std::vector<CnnSample> cnn_samples(const Data& d, const std::vector<std::size_t>& idx) {
    std::vector<CnnSample> s;
    for (const std::size_t i : idx)
        s.push_back({d.image(i), d.samples[i].steer, d.samples[i].throttle});
    return s;
}
void cnn_done(const Split& sp, const Data& d, CnnPeer& cnn, Method& m, const Options& o) {
    predict_each(sp, m, [&](std::size_t i) { return cnn.predict(d.image(i)); });
    m.model_bytes = cnn.parameter_bytes();
    m.params = {{"epochs", o.epochs},
                {"batch", o.batch},
                {"optimizer", "adam, lr 1e-3 (DonkeyCar's)"},
                {"loss", "sum of the two outputs' mean squared errors"},
                {"threads", 1},
                {"adam_state_bytes", 2 * cnn.parameter_bytes()}};
}
void run_cnn_offline(const Data& d, const Split& sp, const Options& o, Method& m) {
    CnnPeer cnn(d.width, d.height, o.seed);
    const auto s = cnn_samples(d, sp.train);
    const auto t0 = Clock::now();
    cnn.train(s, o.epochs, o.batch, o.progress);
    m.train_s += seconds_since(t0);
    cnn_done(sp, d, cnn, m, o);
}
void run_cnn_online(const Data& d, const Split& sp, const Options& o, Method& m) {
    CnnPeer cnn(d.width, d.height, o.seed);
    const auto s = cnn_samples(d, sp.train);
    Progress bar("cnn online " + sp.scenario, s.size(), o.progress);
    const auto t0 = Clock::now();
    for (std::size_t i = 0; i < s.size(); ++i) {
        (void)cnn.predict(s[i].rgb);  // what it would steer, then one step on the frame
        cnn.step(s[i]);
        bar.tick(i + 1);
    }
    m.train_s += seconds_since(t0);
    cnn_done(sp, d, cnn, m, o);
    m.params["batch"] = 1;
}

// ---- Cost against the number of samples ----------------------------------------------

struct CostPoint {
    std::string method;
    std::size_t n = 0;
    double train_s = 0;
    bool extrapolated = false;  // predicted over the budget along the measured growth, not run
};

std::vector<CostPoint> cost_curve(const Data& d, const Options& o) {
    using Train = std::function<void(const std::vector<std::size_t>&)>;
    std::vector<std::pair<std::string, Train>> methods;
    methods.emplace_back("qhebb", [&](const std::vector<std::size_t>& idx) {
        CarLearner car(g_peers_brain);
        for (const std::size_t i : idx)
            if (car.see(d.view(i), d.roi_top_row)) {
                (void)car.drive();
                car.learn(d.samples[i].steer, d.samples[i].throttle);
            }
    });
    methods.emplace_back("ridge", [&](const std::vector<std::size_t>& idx) {
        const Eigen::MatrixXf x = rows_of(d, idx);
        Ridge r;
        r.fit(Standard(x)(x), steer_of(d, idx), 100);
    });
    methods.emplace_back("rtrees", [&](const std::vector<std::size_t>& idx) {
        forest()->train(cv::ml::TrainData::create(as_cv(rows_of(d, idx)), cv::ml::ROW_SAMPLE,
                                                  as_cv(steer_of(d, idx))));
    });
    methods.emplace_back("knearest", [&](const std::vector<std::size_t>& idx) {
        auto kn = cv::ml::KNearest::create();
        kn->setIsClassifier(false);
        kn->train(cv::ml::TrainData::create(as_cv(rows_of(d, idx)), cv::ml::ROW_SAMPLE,
                                            as_cv(steer_of(d, idx))));
    });
    methods.emplace_back("ann_mlp", [&](const std::vector<std::size_t>& idx) {
        const Eigen::MatrixXf x = rows_of(d, idx);
        perceptron()->train(cv::ml::TrainData::create(as_cv(Standard(x)(x)), cv::ml::ROW_SAMPLE,
                                                      as_cv(steer_of(d, idx))));
    });
    if (CnnPeer::available()) {
        methods.emplace_back("cnn_offline", [&](const std::vector<std::size_t>& idx) {
            CnnPeer cnn(d.width, d.height, o.seed);
            cnn.train(cnn_samples(d, idx), o.epochs, o.batch, false);
        });
        methods.emplace_back("cnn_online", [&](const std::vector<std::size_t>& idx) {
            CnnPeer cnn(d.width, d.height, o.seed);
            for (const CnnSample& s : cnn_samples(d, idx)) cnn.step(s);
        });
    }
    std::vector<CostPoint> pts;
    Progress bar("cost against samples", methods.size() * o.curve.size(), o.progress);
    std::size_t done = 0;
    for (const auto& [name, train] : methods) {
        std::vector<CostPoint> measured;  // this method's, in order
        for (const std::size_t n : o.curve) {
            CostPoint p{name, n, 0, false};
            // The growth so far: the log-log slope of the last two measured points (linear
            // from one point alone).
            double predicted = 0;
            if (!measured.empty()) {
                const CostPoint& b = measured.back();
                double slope = 1;
                if (measured.size() >= 2) {
                    const CostPoint& a = measured[measured.size() - 2];
                    slope = std::log(b.train_s / a.train_s) /
                            std::log(static_cast<double>(b.n) / static_cast<double>(a.n));
                }
                predicted =
                    b.train_s * std::pow(static_cast<double>(n) / static_cast<double>(b.n), slope);
            }
            if (!measured.empty() && predicted > o.curve_budget_s) {
                p.train_s = predicted, p.extrapolated = true;
            } else {
                const auto idx = cycled(d.train, n);
                const auto t0 = Clock::now();
                train(idx);
                p.train_s = seconds_since(t0);
                measured.push_back(p);
            }
            pts.push_back(p);
            bar.tick(++done);
        }
    }
    return pts;
}

// ---- Report ---------------------------------------------------------------------------

nlohmann::json interval_json(const std::optional<Interval>& i) {
    return i ? nlohmann::json{i->lo, i->hi} : nlohmann::json();
}
nlohmann::json method_json(const Method& m, const Method& qhebb) {
    if (!m.present) return {{"name", m.name}, {"present", false}, {"why", m.absent_why}};
    nlohmann::json scenarios = nlohmann::json::object();
    for (const auto& [name, sc] : m.scenarios)
        scenarios[name] = {{"unimodal_rmse", sc.unimodal_rmse},
                           {"unimodal_frames", sc.unimodal},
                           {"multimodal_valid", sc.multimodal_valid},
                           {"multimodal_frames", sc.multimodal}};
    return {
        {"name", m.name},
        {"kind", m.kind},
        {"present", true},
        {"unimodal_rmse", m.score.unimodal_rmse},
        {"multimodal_valid", m.score.multimodal_valid},
        {"multimodal_valid_interval", interval_json(m.valid_interval)},
        {"qhebb_lead_multimodal_valid",
         &m == &qhebb ? nlohmann::json()
                      : nlohmann::json(qhebb.score.multimodal_valid - m.score.multimodal_valid)},
        {"qhebb_lead_multimodal_valid_interval", interval_json(m.qhebb_lead)},
        {"fork_valid", m.score.fork_valid},
        {"obstacle_valid", m.score.obstacle_valid},
        {"train_s", m.train_s},
        {"train_per_sample_us", m.train_per_sample_us},
        {"frame_us", m.frame_us},
        {"predict_us", m.predict_us},
        {"model_bytes", m.model_bytes},
        {"scenarios", scenarios},
        {"params", m.params}};
}

void write_plots(const std::string& out, const std::vector<Method>& methods,
                 const std::vector<CostPoint>& curve) {
    plot::Panel cost{"Training cost against samples (log-log; dots: extrapolated, not measured)",
                     "log10 samples",
                     "log10 training time (s)",
                     {}};
    std::vector<std::string> names;
    for (const CostPoint& p : curve)
        if (std::find(names.begin(), names.end(), p.method) == names.end())
            names.push_back(p.method);
    for (const std::string& n : names) {
        plot::Series s{n, {}, {}}, e{n + " (extrapolated)", {}, {}};
        e.points = true;
        for (const CostPoint& p : curve) {
            if (p.method != n) continue;
            plot::Series& to = p.extrapolated ? e : s;
            to.x.push_back(std::log10(static_cast<double>(p.n)));
            to.y.push_back(std::log10(std::max(p.train_s, 1e-6)));
        }
        cost.series.push_back(s);
        if (!e.x.empty()) cost.series.push_back(e);
    }
    plot::Panel valid{"Multimodal segments: share of predictions within 0.1 of a right value",
                      "method",
                      "share",
                      {},
                      0,
                      1};
    plot::Panel err{"Unimodal segments: steering RMSE (stick units)", "method", "RMSE", {}};
    double x = 0;
    for (const Method& m : methods) {
        if (!m.present) continue;
        valid.series.push_back({m.name, {x}, {m.score.multimodal_valid}, true, 0.8});
        err.series.push_back({m.name, {x}, {m.score.unimodal_rmse}, true, 0.8});
        x += 1;
    }
    plot::write_png(out + "/cost.png", plot::render({cost}, 1000, 500));
    plot::write_png(out + "/accuracy.png", plot::render({valid, err}, 1000, 380));
}

std::string markdown(const nlohmann::json& j) {
    std::ostringstream md;
    md << "# solar bench peers\n\n"
       << fmt::format("Machine: {} ({} CPUs); every method single-threaded.\n\n",
                      j["machine"]["cpu"].get<std::string>(), j["machine"]["cpus"].get<unsigned>())
       << fmt::format(
              "Dataset: {} training frames, {} test frames: {} multimodal in {} passes (right "
              "values more than 0.2 apart; {} marked in segments), {} unimodal. Per scenario "
              "each method learns from its training log, then predicts its test log. In "
              "brackets: the 90 % interval of a multimodal share, bootstrapped over the "
              "passes.\n\n",
              j["dataset"]["train_frames"].get<std::size_t>(),
              j["dataset"]["test_frames"].get<std::size_t>(),
              j["dataset"]["test_multimodal_frames"].get<std::size_t>(),
              j["dataset"]["test_multimodal_passes"].get<std::size_t>(),
              j["dataset"]["test_segment_frames"].get<std::size_t>(),
              j["dataset"]["test_unimodal_frames"].get<std::size_t>())
       << "| method | kind | unimodal RMSE | multimodal valid | qHebb's lead | fork | obstacle | "
          "training | per training frame (µs) | predict (µs) | model bytes |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    // A figure and its interval ("–" where there is none).
    const auto with_interval = [](const nlohmann::json& v, const nlohmann::json& i) {
        if (v.is_null()) return std::string("–");
        if (i.is_null()) return fmt::format("{:.3f}", v.get<double>());
        return fmt::format("{:.3f} ({:.3f} to {:.3f})", v.get<double>(), i[0].get<double>(),
                           i[1].get<double>());
    };
    for (const auto& m : j["methods"]) {
        if (!m["present"].get<bool>()) {
            md << fmt::format("| {} | absent: {} | | | | | | | | | |\n",
                              m["name"].get<std::string>(), m["why"].get<std::string>());
            continue;
        }
        md << fmt::format(
            "| {} | {} | {:.3f} | {} | {} | {:.3f} | {:.3f} | {:.2f} s | {} | {:.0f} | {} |\n",
            m["name"].get<std::string>(), m["kind"].get<std::string>(),
            m["unimodal_rmse"].get<double>(),
            with_interval(m["multimodal_valid"], m["multimodal_valid_interval"]),
            with_interval(m["qhebb_lead_multimodal_valid"],
                          m["qhebb_lead_multimodal_valid_interval"]),
            m["fork_valid"].get<double>(), m["obstacle_valid"].get<double>(),
            m["train_s"].get<double>(),
            m["kind"] == "online" ? fmt::format("{:.0f}", m["frame_us"].get<double>())
                                  : std::string("–"),
            m["predict_us"].get<double>(), m["model_bytes"].get<std::size_t>());
    }
    // Per scenario: where a method gains or loses its pooled figures.
    std::vector<std::string> names;
    for (const auto& m : j["methods"])
        if (m["present"].get<bool>())
            for (const auto& [name, sc] : m["scenarios"].items())
                if (std::find(names.begin(), names.end(), name) == names.end())
                    names.push_back(name);
    md << "\nPer scenario: unimodal RMSE / multimodal valid (frames: unimodal / multimodal)\n\n"
       << "| method |";
    for (const std::string& n : names) md << " " << n << " |";
    md << "\n|---|" << [&] {
        std::string r;
        for (std::size_t i = 0; i < names.size(); ++i) r += "---|";
        return r;
    }() << "\n";
    for (const auto& m : j["methods"]) {
        if (!m["present"].get<bool>()) continue;
        md << "| " << m["name"].get<std::string>() << " |";
        for (const std::string& n : names) {
            if (!m["scenarios"].contains(n)) {
                md << " |";
                continue;
            }
            const auto& sc = m["scenarios"][n];
            const auto score_or_dash = [&](const char* frames, const char* key) {
                return sc[frames].get<std::size_t>() > 0
                           ? fmt::format("{:.3f}", sc[key].get<double>())
                           : std::string("–");
            };
            md << fmt::format(" {} / {} ({} / {}) |",
                              score_or_dash("unimodal_frames", "unimodal_rmse"),
                              score_or_dash("multimodal_frames", "multimodal_valid"),
                              sc["unimodal_frames"].get<std::size_t>(),
                              sc["multimodal_frames"].get<std::size_t>());
        }
        md << "\n";
    }
    md << "\n| figure | value |\n|---|---|\n";
    for (const char* k :
         {"qhebb_frame_us", "cnn_frame_us", "cnn_over_qhebb_frame_cost", "qhebb_multimodal_valid",
          "best_peer_multimodal_valid", "qhebb_multimodal_valid_interval",
          "qhebb_lead_multimodal_valid", "qhebb_lead_multimodal_valid_interval",
          "qhebb_unimodal_rmse", "best_peer_unimodal_rmse", "qhebb_update_bandwidth_ratio"})
        md << fmt::format("| `{}` | {} |\n", k, j[k].dump());
    md << "\nTraining cost against samples (s; * not run: predicted over the budget along the "
          "log-log slope of the last two measured points, or linearly from one)"
          "\n\n| method | samples | training (s) |\n|---|---|---|\n";
    for (const auto& p : j["cost_curve"])
        md << fmt::format("| {} | {} | {:.3g}{} |\n", p["method"].get<std::string>(),
                          p["n"].get<std::size_t>(), p["train_s"].get<double>(),
                          p["extrapolated"].get<bool>() ? " *" : "");
    return md.str();
}

int run_peers(const Options& o) {
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    std::string dir = o.dataset, error;
    if (dir.empty()) {  // record one first
        dir = o.out + "/dataset";
        DatasetOptions dso;
        dso.out = dir;
        dso.progress = o.progress;
        if (o.tiny) {
            dso.scenarios = {"fork", "obstacle"};
            dso.train_s = 8, dso.test_s = 6;
        } else {
            dso.scenarios = default_dataset_scenarios();
        }
        if (make_dataset(dso, error).empty()) {
            std::cerr << "solar bench peers: " << error << "\n";
            return 2;
        }
    }
    std::ifstream mf(dir + "/dataset.json");
    const nlohmann::json manifest = nlohmann::json::parse(mf, nullptr, false);
    if (manifest.is_discarded() || !manifest.contains("logs")) {
        std::cerr << "solar bench peers: " << dir << "/dataset.json is missing or not JSON\n";
        return 2;
    }
    Data d;
    if (!load(dir, manifest, d, o.progress, error)) {
        std::cerr << "solar bench peers: " << error << "\n";
        return 2;
    }
    if (d.train.empty() || d.test.empty()) {
        std::cerr << "solar bench peers: the dataset needs train and test logs\n";
        return 2;
    }

    const std::vector<Split> splits = splits_of(d);
    std::vector<Method> methods;
    double bandwidth_ratio = 0;
    auto add = [&](std::string name, std::string kind, bool present, std::string why,
                   const std::function<void(const Split&, Method&)>& run) {
        Method m;
        m.name = std::move(name), m.kind = std::move(kind);
        m.present = present, m.absent_why = std::move(why);
        m.pred.assign(d.samples.size(), 0.f);
        if (m.present) {
            Progress bar(m.name, splits.size(), o.progress && m.kind == "batch");
            for (std::size_t i = 0; i < splits.size(); ++i) {
                run(splits[i], m);
                bar.tick(i + 1);
            }
            m.train_per_sample_us = 1e6 * m.train_s / static_cast<double>(d.train.size());
            if (m.kind == "online") m.frame_us = m.train_per_sample_us;
            m.predict_us = 1e6 * m.predict_s / static_cast<double>(d.test.size());
            score(d, splits, m);
        }
        methods.push_back(std::move(m));
    };
    QhebbParts parts;
    CarLearner car(g_peers_brain);
    add("qhebb", "online", true, "",
        [&](const Split& sp, Method& m) { run_qhebb(d, sp, m, parts, car, o.progress); });
    {
        Method& q = methods.back();
        q.train_s = parts.features_s + parts.predict_s + parts.lesson_s;
        const double n = static_cast<double>(parts.frames);
        q.frame_us = q.train_per_sample_us = 1e6 * q.train_s / n;
        q.params = {{"features_us", 1e6 * parts.features_s / n},
                    {"predict_us", 1e6 * parts.predict_s / n},
                    {"lesson_us", 1e6 * parts.lesson_s / n},
                    {"test_features_us",
                     1e6 * parts.test_features_s / static_cast<double>(parts.test_frames)},
                    {"steer_channels", cfg::kSteerChannels},
                    {"inputs", cfg::kInputs},
                    {"q", car.brain().steer.params().q},
                    {"gamma", car.brain().steer.params().gamma}};
        q.model_bytes =
            sizeof(cfg::SteerLearner) + sizeof(cfg::ThrottleLearner) + sizeof(cfg::SteerRegression);
        bandwidth_ratio = update_bandwidth_ratio(car, q.params);
    }
    add("ridge", "batch", true, "", [&](const Split& sp, Method& m) { run_ridge(d, sp, m); });
    add("rtrees", "batch", true, "", [&](const Split& sp, Method& m) { run_forest(d, sp, m); });
    add("knearest", "batch", true, "", [&](const Split& sp, Method& m) { run_knn(d, sp, m); });
    add("ann_mlp", "batch", true, "", [&](const Split& sp, Method& m) { run_mlp(d, sp, m); });
    const bool torch = CnnPeer::available();
    const std::string no_torch = torch ? "" : "this build has no libtorch (SOLAR_WITH_TORCH off)";
    add("cnn_offline", "batch", torch, no_torch,
        [&](const Split& sp, Method& m) { run_cnn_offline(d, sp, o, m); });
    add("cnn_online", "online", torch, no_torch,
        [&](const Split& sp, Method& m) { run_cnn_online(d, sp, o, m); });
    const std::vector<CostPoint> curve = cost_curve(d, o);

    // How sure the multimodal shares are: the test's passes, each method's share and qHebb's
    // lead over it bootstrapped over them (the same draws for every method).
    const std::vector<ScoredFrame> test_frames = scored_frames(d, d.test);
    const auto test_passes = passes(test_frames);
    const auto valid_at = [&](const Method& m, std::size_t k) {
        return valid(test_frames[k], m.pred[d.test[k]]) ? 1.0 : 0.0;
    };
    for (Method& m : methods) {
        if (!m.present) continue;
        m.valid_interval =
            bootstrap_over_passes(test_passes, [&](std::size_t k) { return valid_at(m, k); });
        if (&m != &methods.front())
            m.qhebb_lead = bootstrap_over_passes(test_passes, [&](std::size_t k) {
                return valid_at(methods.front(), k) - valid_at(m, k);
            });
    }

    const Method& q = methods.front();
    const Method* best_valid = nullptr;
    const Method* best_rmse = nullptr;
    const Method* cnn_online = nullptr;
    for (const Method& m : methods) {
        if (&m == &q || !m.present) continue;
        if (!best_valid || m.score.multimodal_valid > best_valid->score.multimodal_valid)
            best_valid = &m;
        if (!best_rmse || m.score.unimodal_rmse < best_rmse->score.unimodal_rmse) best_rmse = &m;
        if (m.name == "cnn_online") cnn_online = &m;
    }
    std::size_t segment = 0;
    for (const std::size_t i : d.test) segment += d.samples[i].kind != 0 ? 1U : 0U;
    nlohmann::json j = {
        {"machine", {{"cpu", cpu_name()}, {"cpus", cpu_count()}}},
        {"protocol",
         "per scenario: learn from its training log (online: one pass, in order), then predict "
         "its test log (another world seed); scores pool every scenario's test frames"},
        {"dataset",
         {{"folder", dir},
          {"train_frames", d.train.size()},
          {"test_frames", d.test.size()},
          {"test_segment_frames", segment},
          {"test_multimodal_frames", q.score.multimodal},
          {"test_multimodal_passes", test_passes.size()},
          {"test_unimodal_frames", q.score.unimodal},
          {"features", kDense},
          {"logs", manifest["logs"]}}},
        {"methods", nlohmann::json::array()},
        {"qhebb_frame_us", q.frame_us},
        {"cnn_frame_us", cnn_online ? nlohmann::json(cnn_online->frame_us) : nlohmann::json()},
        {"cnn_over_qhebb_frame_cost",
         cnn_online ? nlohmann::json(cnn_online->frame_us / q.frame_us) : nlohmann::json()},
        {"qhebb_multimodal_valid", q.score.multimodal_valid},
        {"best_peer_multimodal_valid", best_valid ? best_valid->score.multimodal_valid : 0.0},
        {"best_peer_multimodal", best_valid ? best_valid->name : ""},
        {"qhebb_multimodal_valid_interval", interval_json(q.valid_interval)},
        {"qhebb_lead_multimodal_valid",
         best_valid ? q.score.multimodal_valid - best_valid->score.multimodal_valid : 0.0},
        {"qhebb_lead_multimodal_valid_interval",
         best_valid ? interval_json(best_valid->qhebb_lead) : nlohmann::json()},
        {"qhebb_unimodal_rmse", q.score.unimodal_rmse},
        {"best_peer_unimodal_rmse", best_rmse ? best_rmse->score.unimodal_rmse : 0.0},
        {"best_peer_unimodal", best_rmse ? best_rmse->name : ""},
        {"qhebb_update_bandwidth_ratio", bandwidth_ratio},
        {"cost_curve", nlohmann::json::array()}};
    // The acceptance figures, judged here (the README reports them).
    j["meets"] = {
        {"cnn_over_qhebb_frame_cost_ge_100",
         cnn_online ? nlohmann::json(cnn_online->frame_us >= 100 * q.frame_us) : nlohmann::json()},
        {"multimodal_valid_above_every_peer",
         !best_valid || q.score.multimodal_valid > best_valid->score.multimodal_valid},
        {"unimodal_rmse_within_20pct_of_best_peer",
         !best_rmse || q.score.unimodal_rmse <= 1.2 * best_rmse->score.unimodal_rmse},
        {"update_bandwidth_ratio_ge_0.3", bandwidth_ratio >= 0.3}};
    for (const Method& m : methods) j["methods"].push_back(method_json(m, q));
    for (const CostPoint& p : curve)
        j["cost_curve"].push_back({{"method", p.method},
                                   {"n", p.n},
                                   {"train_s", p.train_s},
                                   {"extrapolated", p.extrapolated}});
    std::ofstream(o.out + "/report.json") << j.dump(1) << "\n";
    const std::string md = markdown(j);
    std::ofstream(o.out + "/report.md") << md;
    write_plots(o.out, methods, curve);
    std::cout << md;
    return 0;
}

}  // namespace

void add_peers_command(CLI::App& bench) {
    auto o = std::make_shared<Options>();
    auto* c = bench.add_subcommand(
        "peers", "qHebb against ridge, OpenCV ml and a DonkeyCar CNN on one steering dataset");
    c->add_option("--out", o->out, "Folder for report.json, report.md and the plots")->required();
    c->add_option("--dataset", o->dataset,
                  "A folder `solar dataset` wrote (default: record one into OUT/dataset)");
    c->add_flag("--tiny", o->tiny,
                "A few hundred frames of fork and obstacle, one epoch, cost at 100 and 300 "
                "samples (overriding --epochs and --curve): every code path, in a minute (the "
                "test command's run)");
    c->add_option("--epochs", o->epochs, "The offline CNN's epochs")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    c->add_option("--curve", o->curve, "Sample counts of the cost curve")->capture_default_str();
    c->add_option("--curve-budget-s", o->curve_budget_s,
                  "A cost point predicted to take longer is extrapolated, and marked so")
        ->capture_default_str();
    c->add_flag("!--no-progress", o->progress, "No progress bars");
    c->callback([o] {
        if (o->tiny) {
            o->epochs = 1;
            o->curve = {100, 300};
        }
        exit_code() = run_peers(*o);
    });
}

void add_dataset_command(CLI::App& app) {
    auto o = std::make_shared<DatasetOptions>();
    o->scenarios = default_dataset_scenarios();
    auto* c = app.add_subcommand(
        "dataset", "Record the steering dataset of `solar bench peers` (drive logs, dataset.json)");
    c->add_option("--out", o->out, "Folder for the logs")->required();
    c->add_option("--scenarios", o->scenarios,
                  "Scenarios, each driven once for train, once for test")
        ->capture_default_str();
    c->add_option("--train-s", o->train_s, "Seconds the person drives per training log")
        ->capture_default_str();
    c->add_option("--test-s", o->test_s, "Seconds per test log (another world seed)")
        ->capture_default_str();
    c->add_flag("!--no-progress", o->progress, "No progress bars");
    c->callback([o] {
        std::string error;
        const auto logs = make_dataset(*o, error);
        if (logs.empty()) {
            std::cerr << "solar dataset: " << error << "\n";
            exit_code() = 2;
            return;
        }
        for (const DatasetLog& l : logs)
            fmt::print(
                "{} {}: {} frames, {} multimodal (the person within 0.1 of a right value on "
                "{:.0f} %)\n",
                l.scenario, l.role, l.frames, l.multimodal,
                l.multimodal ? 100.0 * static_cast<double>(l.person_valid) /
                                   static_cast<double>(l.multimodal)
                             : 0.0);
    });
}

}  // namespace solar::cli
