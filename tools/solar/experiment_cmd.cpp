// `solar experiment fork`: a two-valued target that averaging regressors get wrong, learned
// online by qHebb, with OpenCV ml RTrees and KNearest on the same data as peers.
// `solar model info FILE [--part steer|throttle]`: what a model file (or one model of the
// drive app's model file) holds, or why it is refused.
#include "experiment_cmd.hpp"

#include <fmt/format.h>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>
#include <optional>
#include <random>
#include <solar/host_sim/board.hpp>
#include <solar/learn/learn.hpp>
#include <sstream>
#include <vector>

#include "../plot/plot.hpp"
#include "channels_cmd.hpp"
#include "drive/brain.hpp"

namespace solar::cli {
namespace {

namespace ch = solar::channels;
namespace ln = solar::learn;
using nlohmann::json;

struct ExperimentOptions {
    std::string out;
    std::string save_model;
    bool json = false;
    unsigned seed = 1;
};

bool prepare_out(const std::string& out) {
    if (out.empty()) return true;
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) std::cerr << "solar experiment: cannot create " << out << ": " << ec.message() << "\n";
    return !ec;
}

// Peers that average: OpenCV ml random forest and k-nearest-neighbour regression.
struct Peers {
    cv::Ptr<cv::ml::RTrees> rtrees = cv::ml::RTrees::create();
    cv::Ptr<cv::ml::KNearest> knn = cv::ml::KNearest::create();
    void train(const cv::Mat& x, const cv::Mat& y, unsigned seed) {
        cv::theRNG().state = seed;
        rtrees->setMaxDepth(12);
        rtrees->setMinSampleCount(5);
        rtrees->setTermCriteria({cv::TermCriteria::MAX_ITER, 50, 0});
        rtrees->train(cv::ml::TrainData::create(x, cv::ml::ROW_SAMPLE, y));
        knn->setIsClassifier(false);
        knn->setDefaultK(10);
        knn->train(cv::ml::TrainData::create(x, cv::ml::ROW_SAMPLE, y));
    }
    float rtree(const cv::Mat& row) const { return rtrees->predict(row); }
    float nearest(const cv::Mat& row) const {
        cv::Mat res;
        knn->findNearest(row, 10, res);
        return res.at<float>(0, 0);
    }
};

constexpr int kForkIn = 15, kForkOut = 15;
using ForkLearner = ln::QHebb<kForkIn, kForkOut, float>;

int run_fork(const ExperimentOptions& o) {
    if (!prepare_out(o.out)) return 2;
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kForkIn>> in_enc({0.f, 1.f});
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kForkOut>> out_enc({-1.f, 1.f});
    auto learner = std::make_unique<ForkLearner>();
    ln::Params p;
    p.q = 4;
    p.gamma = 0.01;
    learner->reset(p);

    std::mt19937_64 rng(o.seed);
    std::uniform_real_distribution<float> unit(0.f, 1.f);
    std::normal_distribution<float> noise(0.f, 0.02f);
    const int n_train = 5000, n_test = 1000;
    cv::Mat xs(n_train, 1, CV_32F), ys(n_train, 1, CV_32F);
    for (int i = 0; i < n_train; ++i) {
        const float x = unit(rng), y = (unit(rng) < 0.5f ? -0.5f : 0.5f) + noise(rng);
        xs.at<float>(i) = x, ys.at<float>(i) = y;
        ln::SparseInput<float, kForkIn, 3> v;
        v.add(in_enc.encode(x), 0);
        learner->update(v, ln::output_from<float, kForkOut>(out_enc.encode(y)));
    }
    Peers peers;
    peers.train(xs, ys, o.seed);

    const auto left = ln::prior_side(out_enc.layout(), true, 0.f, 0.2f);
    int q_hit = 0, prior_hit = 0, rt_hit = 0, knn_hit = 0;
    auto near_branch = [](double y) { return std::abs(std::abs(y) - 0.5) <= 0.05; };
    plot::Series train{"training data", {}, {}, false, 0, true};
    plot::Series sq{"qHebb, strongest mode", {}, {}, false, 0, true};
    plot::Series sp{"qHebb with a left prior", {}, {}, false, 0, true};
    plot::Series srt{"RTrees", {}, {}, false, 0, true};
    plot::Series sknn{"KNearest (k=10)", {}, {}, false, 0, true};
    for (int i = 0; i < 400; ++i)
        train.x.push_back(xs.at<float>(i)), train.y.push_back(ys.at<float>(i));
    for (int i = 0; i < n_test; ++i) {
        const float x = unit(rng);
        ln::SparseInput<float, kForkIn, 3> v;
        v.add(in_enc.encode(x), 0);
        ch::Dense<float, kForkOut> u;
        learner->predict(v, u);
        const auto plain = ln::select_mode<3>(out_enc.layout(), u);
        const auto with_prior = ln::select_mode<3>(out_enc.layout(), u, &left);
        const double yq = plain.ok() ? static_cast<double>(plain.mode().value) : std::nan("");
        const double yp =
            with_prior.ok() ? static_cast<double>(with_prior.mode().value) : std::nan("");
        const cv::Mat row(1, 1, CV_32F, cv::Scalar(x));
        const double yr = static_cast<double>(peers.rtree(row)),
                     yk = static_cast<double>(peers.nearest(row));
        q_hit += near_branch(yq);
        prior_hit += std::abs(yp + 0.5) <= 0.05;
        rt_hit += near_branch(yr);
        knn_hit += near_branch(yk);
        if (i < 300) {
            sq.x.push_back(x), sq.y.push_back(yq);
            sp.x.push_back(x), sp.y.push_back(yp);
            srt.x.push_back(x), srt.y.push_back(yr);
            sknn.x.push_back(x), sknn.y.push_back(yk);
        }
    }
    const double n = n_test;
    const json j = {{"experiment", "fork"},
                    {"train_samples", n_train},
                    {"test_samples", n_test},
                    {"qhebb_mode_hit", q_hit / n},
                    {"qhebb_prior_hit", prior_hit / n},
                    {"rtrees_mode_hit", rt_hit / n},
                    {"knn_mode_hit", knn_hit / n},
                    {"learner_bytes", sizeof(ForkLearner)}};
    if (!o.out.empty()) {
        plot::Panel panel{
            "Fork: y = -0.5 or +0.5 for every x. qHebb keeps both; averaging peers fall between",
            "x",
            "predicted y",
            {train, sq, sp, srt, sknn},
            -1,
            1};
        if (!plot::write_png(o.out + "/fork.png", plot::render({panel}, 1100, 520))) return 2;
        std::ofstream(o.out + "/fork.json") << j.dump(2) << "\n";
    }
    if (!o.save_model.empty()) {
        std::vector<std::byte> bytes(ln::model_bytes<kForkIn, kForkOut, float>());
        ln::save_model(*learner, bytes);
        std::ofstream f(o.save_model, std::ios::binary);
        f.write(reinterpret_cast<const char*>(bytes.data()),
                static_cast<std::streamsize>(bytes.size()));
        if (!f) {
            std::cerr << "solar experiment fork: cannot write " << o.save_model << "\n";
            return 2;
        }
    }
    if (o.json) {
        std::cout << j.dump() << "\n";
    } else {
        fmt::print(
            "fork ({} training samples, {} tests): share of predictions within 0.05 of a branch\n",
            n_train, n_test);
        fmt::print("  qHebb strongest mode  {:.3f}\n  qHebb + left prior    {:.3f} (picks -0.5)\n",
                   q_hit / n, prior_hit / n);
        fmt::print("  RTrees                {:.3f}\n  KNearest (k=10)       {:.3f}\n", rt_hit / n,
                   knn_hit / n);
    }
    return 0;
}

// ---- ik: a planar 2-link arm, end-effector (x, y) -> joint angles (θ1, θ2) ---------------

constexpr int kIkIn = 30, kIkOut = 36;
using IkLearner = ln::QHebb<kIkIn * kIkIn, kIkOut * kIkOut, float>;

struct Arm {
    static std::array<double, 2> fk(double t1, double t2) {
        return {std::cos(t1) + std::cos(t1 + t2), std::sin(t1) + std::sin(t1 + t2)};
    }
};

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return std::nan("");
    std::sort(v.begin(), v.end());
    const auto i = static_cast<std::size_t>(
        std::clamp(p * static_cast<double>(v.size() - 1), 0.0, static_cast<double>(v.size() - 1)));
    return v[i];
}

int run_ik(const ExperimentOptions& o) {
    if (!prepare_out(o.out)) return 2;
    const double pi = std::numbers::pi;
    using InL = ch::LinearLayout<float, kIkIn>;
    using OutL = ch::ModularLayout<float, kIkOut>;
    const ch::Encoder<ch::Cos2Basis, InL> in_enc({-2.05f, 2.05f});
    const ch::Encoder<ch::Cos2Basis, OutL> out_enc(
        {static_cast<float>(-pi), static_cast<float>(2 * pi)});
    auto learner = std::make_unique<IkLearner>();
    ln::Params p;
    p.q = 8;
    p.gamma = 0.0005;
    learner->reset(p);

    std::mt19937_64 rng(o.seed);
    std::uniform_real_distribution<double> angle(-pi, pi);
    const int n_train = 20000, n_test = 1000;
    cv::Mat xs(n_train, 2, CV_32F), ys(n_train, 4, CV_32F);
    for (int i = 0; i < n_train; ++i) {
        const double t1 = angle(rng), t2 = angle(rng);
        const auto e = Arm::fk(t1, t2);
        ln::SparseInput<float, kIkIn * kIkIn, 9> v;
        v.add(ch::joint(in_enc.encode(static_cast<float>(e[0])),
                        in_enc.encode(static_cast<float>(e[1]))),
              0);
        const auto u = ln::output_from<float, kIkOut * kIkOut, 9>(ch::joint(
            out_enc.encode(static_cast<float>(t1)), out_enc.encode(static_cast<float>(t2))));
        learner->update(v, u);
        xs.at<float>(i, 0) = static_cast<float>(e[0]),
                        xs.at<float>(i, 1) = static_cast<float>(e[1]);
        const double t[4] = {std::cos(t1), std::sin(t1), std::cos(t2), std::sin(t2)};
        for (int k = 0; k < 4; ++k) ys.at<float>(i, k) = static_cast<float>(t[k]);
    }
    // Peers regress (cos, sin) of both angles, one model per output.
    std::array<Peers, 4> peers;
    for (int k = 0; k < 4; ++k)
        peers[static_cast<std::size_t>(k)].train(xs, ys.col(k).clone(),
                                                 o.seed + static_cast<unsigned>(k));

    // Elbow-up prior: favours θ2 in (0, π).
    ch::Dense<float, kIkOut * kIkOut> elbow_up;
    for (int k2 = 0; k2 < kIkOut; ++k2) {
        const double t2 = static_cast<double>(out_enc.layout().value(static_cast<float>(k2)));
        const float w = static_cast<float>(1.0 / (1.0 + std::exp(-std::sin(t2) / 0.15)) + 1e-3);
        for (int k1 = 0; k1 < kIkOut; ++k1) elbow_up(k1 + kIkOut * k2) = w;
    }

    std::vector<double> err_q, err_rt, err_knn;
    int up = 0, decoded_with_prior = 0;
    plot::Series tq{"qHebb", {}, {}, false, 0, true}, trt{"RTrees", {}, {}, false, 0, true},
        tkn{"KNearest (k=10)", {}, {}, false, 0, true};
    auto ch_static = std::make_unique<ch::Dense<float, kIkOut * kIkOut>>();
    for (int i = 0; i < n_test; ++i) {
        const double t1 = angle(rng), t2 = angle(rng);
        const auto target = Arm::fk(t1, t2);
        ln::SparseInput<float, kIkIn * kIkIn, 9> v;
        v.add(ch::joint(in_enc.encode(static_cast<float>(target[0])),
                        in_enc.encode(static_cast<float>(target[1]))),
              0);
        ch::Dense<float, kIkOut* kIkOut>& u = *ch_static;
        learner->predict(v, u);
        const auto plain = ln::select_mode_2d<4>(out_enc.layout(), out_enc.layout(), u);
        const auto with_prior =
            ln::select_mode_2d<4>(out_enc.layout(), out_enc.layout(), u, &elbow_up);
        auto fk_err = [&](double a, double b) {
            const auto e = Arm::fk(a, b);
            return std::hypot(e[0] - target[0], e[1] - target[1]) / 2.0;
        };
        if (plain.ok()) {
            err_q.push_back(fk_err(static_cast<double>(plain.mode().value1),
                                   static_cast<double>(plain.mode().value2)));
            ++decoded_with_prior;
            if (std::sin(static_cast<double>(with_prior.mode().value2)) > 0) ++up;
        } else {
            err_q.push_back(1.0);
        }
        const cv::Mat row =
            (cv::Mat_<float>(1, 2) << static_cast<float>(target[0]), static_cast<float>(target[1]));
        std::array<double, 4> r{}, k{};
        for (std::size_t m = 0; m < 4; ++m) {
            r[m] = static_cast<double>(peers[m].rtree(row));
            k[m] = static_cast<double>(peers[m].nearest(row));
        }
        err_rt.push_back(fk_err(std::atan2(r[1], r[0]), std::atan2(r[3], r[2])));
        err_knn.push_back(fk_err(std::atan2(k[1], k[0]), std::atan2(k[3], k[2])));
        if (i < 400) {
            const double reach = std::hypot(target[0], target[1]);
            tq.x.push_back(reach), tq.y.push_back(err_q.back());
            trt.x.push_back(reach), trt.y.push_back(err_rt.back());
            tkn.x.push_back(reach), tkn.y.push_back(err_knn.back());
        }
    }
    const json j = {
        {"experiment", "ik"},
        {"train_samples", n_train},
        {"test_samples", n_test},
        {"qhebb_fk_err_p50", percentile(err_q, 0.5)},
        {"qhebb_fk_err_p95", percentile(err_q, 0.95)},
        {"qhebb_prior_elbow_up", decoded_with_prior ? static_cast<double>(up) / n_test : 0.0},
        {"rtrees_fk_err_p50", percentile(err_rt, 0.5)},
        {"knn_fk_err_p50", percentile(err_knn, 0.5)},
        {"input_channels", kIkIn * kIkIn},
        {"output_channels", kIkOut * kIkOut},
        {"q", p.q},
        {"gamma", p.gamma},
        {"learner_bytes", sizeof(IkLearner)}};
    if (!o.out.empty()) {
        plot::Panel panel{"2-link arm: forward-kinematics error of the decoded joint angles",
                          "distance of the target from the shoulder (l1 = l2 = 1)",
                          "FK error / (l1 + l2)",
                          {tq, trt, tkn},
                          0,
                          0.6};
        if (!plot::write_png(o.out + "/ik.png", plot::render({panel}, 1100, 520))) return 2;
        std::ofstream(o.out + "/ik.json") << j.dump(2) << "\n";
    }
    if (o.json) {
        std::cout << j.dump() << "\n";
    } else {
        fmt::print("ik ({} training configurations, {} targets): FK error / (l1 + l2)\n", n_train,
                   n_test);
        fmt::print("  qHebb     median {:.4f}  p95 {:.4f}   elbow-up with prior {:.3f}\n",
                   j["qhebb_fk_err_p50"].get<double>(), j["qhebb_fk_err_p95"].get<double>(),
                   j["qhebb_prior_elbow_up"].get<double>());
        fmt::print("  RTrees    median {:.4f}\n  KNearest  median {:.4f}\n",
                   j["rtrees_fk_err_p50"].get<double>(), j["knn_fk_err_p50"].get<double>());
    }
    return 0;
}

// ---- steer: offline steering from host_sim road frames -----------------------------------

constexpr int kSW = 32, kSH = 16, kSPix = 7, kSM = kSW * kSH * kSPix, kSK = 15;
constexpr int kZW = 16, kZH = 8, kZP = kZW * kZH + 1;  // local-regression features
using SteerInput = ln::SparseInput<float, kSM, 3 * kSW * kSH>;
using SteerLearner = ln::QHebb<kSM, kSK, float>;
using SteerZ = Eigen::Matrix<float, kZP, 1>;

struct SteerSample {
    SteerInput v;
    SteerZ z;
    float steer;  // the teacher's stick, -1..1
};

// ALGORITHMS.md 5: region below the horizon, area-downsampled, each pixel channel coded.
SteerSample steer_features(const hal::Frame& f, double horizon_row, float steer) {
    const int top = std::clamp(static_cast<int>(std::ceil(horizon_row)) + 2, 0, f.height - 1);
    const cv::Mat img(f.height, f.width, CV_8UC1, const_cast<std::uint8_t*>(f.data),
                      static_cast<std::size_t>(f.stride_bytes));
    const cv::Mat roi = img.rowRange(top, f.height);
    cv::Mat small, tiny;
    cv::resize(roi, small, {kSW, kSH}, 0, 0, cv::INTER_AREA);
    cv::resize(roi, tiny, {kZW, kZH}, 0, 0, cv::INTER_AREA);
    static const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kSPix>> pix({0.f, 255.f});
    SteerSample s;
    for (int i = 0; i < kSW * kSH; ++i)
        s.v.add(pix.encode(static_cast<float>(small.data[i])), i * kSPix);
    for (int i = 0; i < kZW * kZH; ++i) s.z(i) = static_cast<float>(tiny.data[i]) / 255.f;
    s.z(kZP - 1) = 1.f;
    s.steer = steer;
    return s;
}

struct Score {
    double rmse = 0, corr = 0;
};
Score score(const std::vector<double>& pred, const std::vector<double>& truth) {
    const auto n = static_cast<double>(pred.size());
    double se = 0, mp = 0, mt = 0;
    for (std::size_t i = 0; i < pred.size(); ++i)
        se += (pred[i] - truth[i]) * (pred[i] - truth[i]), mp += pred[i], mt += truth[i];
    mp /= n, mt /= n;
    double cov = 0, vp = 0, vt = 0;
    for (std::size_t i = 0; i < pred.size(); ++i)
        cov += (pred[i] - mp) * (truth[i] - mt), vp += (pred[i] - mp) * (pred[i] - mp),
            vt += (truth[i] - mt) * (truth[i] - mt);
    return {std::sqrt(se / n), vp > 0 && vt > 0 ? cov / std::sqrt(vp * vt) : 0.0};
}

int run_steer(const ExperimentOptions& o) {
    if (!prepare_out(o.out)) return 2;
    std::string error;
    auto sc = solar::host_sim::load_scenario(solar::host_sim::resolve_scenario("loop"), error);
    if (!sc) {
        std::cerr << "solar experiment steer: " << error << "\n";
        return 2;
    }
    sc->seed = o.seed + 10;
    sc->camera.rgb = false;  // the prototype's figures are on luma (ALGORITHMS.md 7)
    const double train_s = 60, test_from_s = 80, test_to_s = 180;
    sc->duration_s = test_to_s + 1;
    auto dev = std::make_unique<solar::host_sim::HostSimBoard::Devices>(*sc, "/tmp", true);
    const double horizon = dev->sim.renderer().horizon_row();
    const hal::PulseCalibration stick = solar::host_sim::Teacher::stick_calibration();
    std::vector<SteerSample> train, test;
    while (dev->sim.now_s() < test_to_s) {
        solar::host_sim::step_manual(*dev);
        const auto f = dev->camera.try_latest();
        if (!f) continue;
        const float steer = static_cast<float>(stick.to_normalised(dev->rc.latest().pulse[0]));
        const double t = dev->sim.now_s();
        if (t <= train_s)
            train.push_back(steer_features(*f, horizon, steer));
        else if (t >= test_from_s)
            test.push_back(steer_features(*f, horizon, steer));
    }
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kSK>> out({-1.f, 1.f});

    struct Variant {
        std::string name;
        ln::Params params;
        bool regression = false;
        std::unique_ptr<SteerLearner> learner = std::make_unique<SteerLearner>();
        std::unique_ptr<ln::LocalRegression<kSK, kZP, float>> local =
            std::make_unique<ln::LocalRegression<kSK, kZP, float>>(
                ln::RegressionParams<float>{0.f, 10.f});
        std::vector<double> pred;
    };
    ln::Params base;
    base.q = 4;
    base.gamma = 0.002;
    std::vector<Variant> variants;
    auto add = [&](std::string name, ln::Weighting w, bool normalise, bool regression) {
        Variant v;
        v.name = std::move(name);
        v.params = base;
        v.params.weighting = w;
        v.params.normalise_columns = normalise;
        v.regression = regression;
        v.learner->reset(v.params);
        variants.push_back(std::move(v));
    };
    add("plain", ln::Weighting::kNone, false, false);
    add("coherence", ln::Weighting::kCoherence, true, false);
    add("divergence", ln::Weighting::kDivergence, false, false);
    add("solar", ln::Weighting::kDivergence, false, true);
    for (const SteerSample& s : train) {
        const auto u = ln::output_from<float, kSK>(out.encode(s.steer));
        for (Variant& v : variants) {
            v.learner->update(s.v, u);
            if (v.regression) v.local->train(s.z, s.steer, u);
        }
    }
    std::vector<double> truth;
    for (const SteerSample& s : test) {
        truth.push_back(static_cast<double>(s.steer));
        for (Variant& v : variants) {
            ch::Dense<float, kSK> u;
            v.learner->predict(s.v, u);
            const auto sel = ln::select_mode<3>(out.layout(), u);
            double y = 0;
            if (sel.ok()) {
                y = static_cast<double>(sel.mode().value);
                if (v.regression)
                    y = static_cast<double>(v.local->refine(sel.mode(), u, s.z, sel.mode().value));
            }
            v.pred.push_back(std::clamp(y, -1.0, 1.0));
        }
    }

    // Reference: ridge regression (lambda = 100) on the same channel features, batch, dual form.
    const auto n = static_cast<Eigen::Index>(train.size()),
               m = static_cast<Eigen::Index>(test.size());
    Eigen::MatrixXf xtr = Eigen::MatrixXf::Zero(n, kSM), xte = Eigen::MatrixXf::Zero(m, kSM);
    Eigen::VectorXf ytr(n);
    for (Eigen::Index i = 0; i < n; ++i) {
        const SteerSample& s = train[static_cast<std::size_t>(i)];
        for (int e = 0; e < s.v.count; ++e)
            xtr(i, s.v.index[static_cast<std::size_t>(e)]) = s.v.value[static_cast<std::size_t>(e)];
        ytr(i) = s.steer;
    }
    for (Eigen::Index i = 0; i < m; ++i) {
        const SteerSample& s = test[static_cast<std::size_t>(i)];
        for (int e = 0; e < s.v.count; ++e)
            xte(i, s.v.index[static_cast<std::size_t>(e)]) = s.v.value[static_cast<std::size_t>(e)];
    }
    const float y_mean = ytr.mean();
    const Eigen::MatrixXd gram =
        (xtr * xtr.transpose()).cast<double>() + 100.0 * Eigen::MatrixXd::Identity(n, n);
    const Eigen::VectorXd alpha = gram.ldlt().solve((ytr.array() - y_mean).matrix().cast<double>());
    const Eigen::VectorXd ridge = (xte * xtr.transpose()).cast<double>() * alpha;
    std::vector<double> ridge_pred;
    for (Eigen::Index i = 0; i < m; ++i)
        ridge_pred.push_back(std::clamp(ridge(i) + static_cast<double>(y_mean), -1.0, 1.0));

    json j = {{"experiment", "steer"},      {"scenario", "loop"}, {"train_frames", train.size()},
              {"test_frames", test.size()}, {"train_s", train_s}, {"test_from_s", test_from_s},
              {"test_to_s", test_to_s},     {"q", base.q},        {"gamma", base.gamma}};
    std::vector<double> frames;
    for (std::size_t i = 0; i < truth.size(); ++i) frames.push_back(static_cast<double>(i));
    plot::Panel panel{"Steering on laps not trained on (loop, 60 s of teaching)",
                      "test frame",
                      "steering (-1..1)",
                      {{"teacher", frames, truth}},
                      -1,
                      1};
    for (Variant& v : variants) {
        const Score sc_v = score(v.pred, truth);
        j[v.name + "_rmse"] = sc_v.rmse;
        j[v.name + "_corr"] = sc_v.corr;
        if (v.name == "plain" || v.name == "solar")
            panel.series.push_back({v.name, frames, v.pred});
    }
    const Score r = score(ridge_pred, truth);
    j["ridge_rmse"] = r.rmse;
    j["ridge_corr"] = r.corr;
    panel.series.push_back({"ridge", frames, ridge_pred});
    for (auto& sr : panel.series)
        sr.x.resize(std::min<std::size_t>(sr.x.size(), 600)), sr.y.resize(sr.x.size());
    if (!o.out.empty()) {
        if (!plot::write_png(o.out + "/steer.png", plot::render({panel}, 1100, 480))) return 2;
        std::ofstream(o.out + "/steer.json") << j.dump(2) << "\n";
    }
    if (o.json) {
        std::cout << j.dump() << "\n";
    } else {
        fmt::print("steer (loop; {} training frames, {} test frames): RMSE / correlation\n",
                   train.size(), test.size());
        for (const char* name : {"plain", "coherence", "divergence", "solar", "ridge"})
            fmt::print("  {:<11} {:.4f} / {:.3f}\n", name,
                       j[std::string(name) + "_rmse"].get<double>(),
                       j[std::string(name) + "_corr"].get<double>());
    }
    return 0;
}

// The bytes of a whole file; nullopt (and a message naming `who`) if it cannot be read.
std::optional<std::vector<char>> read_bytes(const std::string& path, const char* who) {
    std::ifstream f(path, std::ios::binary);
    if (!f) {
        std::cerr << who << ": cannot open " << path << "\n";
        return std::nullopt;
    }
    return std::vector<char>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

std::span<const std::byte> as_bytes(const std::vector<char>& raw) {
    return {reinterpret_cast<const std::byte*>(raw.data()), raw.size()};
}

// A model file, or one model (`part`: "steer", the default, or "throttle") of the drive app's
// model file. On failure `exit_status` is set and a message names `who`: 1 for a damaged
// drive model file (refused), 2 for a part it does not hold or a part asked of a single model.
struct ModelPart {
    std::span<const std::byte> bytes;
    int exit_status = 0;
};
ModelPart model_part(std::span<const std::byte> file, const std::string& part, const char* who) {
    const solar::drive::PairParts parts = solar::drive::split_models(file);
    if (parts.error == ln::LoadError::kBadMagic) {
        if (part.empty()) return {file};  // a single model (or not a model at all)
        std::cerr << who << ": --part is for a drive model file (drive.model)\n";
        return {{}, 2};
    }
    if (parts.error != ln::LoadError::kOk) {
        std::cerr << who << ": refused: a damaged drive model file (" << ln::to_string(parts.error)
                  << ")\n";
        return {{}, 1};
    }
    if (part.empty() || part == "steer") return {parts.steer};
    if (part == "throttle") return {parts.throttle};
    std::cerr << who << ": a drive model file holds 'steer' and 'throttle', not '" << part << "'\n";
    return {{}, 2};
}

// `solar learner show MODEL --out DIR`: the linkage matrix as a heat map and a predicted
// output distribution (for given active inputs, or the output marginal) as bars.
int run_learner_show(const std::string& path, const std::string& part, const std::string& out,
                     const std::string& inputs) {
    const auto file = read_bytes(path, "solar learner show");
    if (!file) return 2;
    const ModelPart model = model_part(as_bytes(*file), part, "solar learner show");
    if (model.exit_status != 0) return model.exit_status;
    const std::span<const std::byte> bytes = model.bytes;
    const ln::ModelInfo info = ln::inspect_model(bytes);
    if (info.status != ln::LoadError::kOk) {
        std::cerr << "solar learner show: " << path << " refused: " << ln::to_string(info.status)
                  << "\n";
        return 1;
    }
    if (!prepare_out(out)) return 2;
    const int k_out = static_cast<int>(info.outputs), m_in = static_cast<int>(info.inputs);
    // C = (s * D)^(1/q) (floating point) or s^(1/q) * root (fixed), read from the payload.
    cv::Mat c(k_out, m_in, CV_64F);
    for (int j = 0; j < m_in; ++j)
        for (int k = 0; k < k_out; ++k) c.at<double>(k, j) = ln::model_linkage(info, bytes, k, j);
    const int width = std::min(1600, std::max(900, m_in * 4));
    const int height = std::min(800, std::max(200, k_out * 12));
    const cv::Mat canvas = plot::heat_map(
        c,
        fmt::format("linkage C: {} output channels (rows) x {} input channels (columns)", k_out,
                    m_in),
        width, height);
    if (!plot::write_png(out + "/linkage.png", canvas)) return 2;

    std::vector<std::pair<int, double>> active;
    std::stringstream ss(inputs);
    for (std::string item; std::getline(ss, item, ',');) {
        const auto colon = item.find(':');
        try {
            const int j = std::stoi(item.substr(0, colon));
            const double v = colon == std::string::npos ? 1.0 : std::stod(item.substr(colon + 1));
            if (j < 0 || j >= m_in || !(v >= 0)) throw std::out_of_range(item);
            active.emplace_back(j, v);
        } catch (const std::exception&) {
            std::cerr << "solar learner show: bad --inputs entry '" << item
                      << "' (index:value, index < " << m_in << ")\n";
            return 2;
        }
    }
    plot::Series dist{active.empty() ? "output marginal (sum over all inputs)"
                                     : "prediction C v for the given inputs",
                      {},
                      {},
                      true};
    for (int k = 0; k < k_out; ++k) {
        double u = 0;
        if (active.empty()) {
            for (int j = 0; j < m_in; ++j) u += c.at<double>(k, j);
        } else {
            for (const auto& [j, v] : active) u += v * c.at<double>(k, j);
        }
        dist.x.push_back(k);
        dist.y.push_back(u);
    }
    const plot::Panel panel{
        "Predicted output distribution", "output channel", "activation", {dist}};
    if (!plot::write_png(out + "/distribution.png", plot::render({panel}, 900, 380))) return 2;
    fmt::print("{}: wrote {}/linkage.png and {}/distribution.png\n", path, out, out);
    return 0;
}

int run_model_info(const std::string& path, const std::string& part, bool as_json) {
    const auto file = read_bytes(path, "solar model info");
    if (!file) return 2;
    const ModelPart model = model_part(as_bytes(*file), part, "solar model info");
    if (model.exit_status != 0) return model.exit_status;
    const std::span<const std::byte> bytes = model.bytes;
    const ln::ModelInfo info = ln::inspect_model(bytes);
    const std::string reason = [&] {
        switch (info.status) {
            case ln::LoadError::kOk:
                return std::string("ok");
            case ln::LoadError::kTruncated:
                return fmt::format("truncated or wrong length: {} bytes, the header says {}",
                                   bytes.size(), info.bytes);
            case ln::LoadError::kBadMagic:
                return std::string("not a solar model (bad magic)");
            case ln::LoadError::kBadVersion:
                return fmt::format("format version {} (this build reads {} to {})", info.version,
                                   ln::kModelVersionOldest, ln::kModelVersion);
            case ln::LoadError::kBadChecksum:
                return std::string("CRC-32 mismatch: the file is corrupted");
            case ln::LoadError::kBadParams:
                return std::string("parameters out of range");
            case ln::LoadError::kBadValues:
                return std::string(
                    "a scale outside [renormalise_below, 1] or a linkage value that is negative, "
                    "NaN or infinite");
            case ln::LoadError::kSizeMismatch:
                return std::string("size mismatch");
            case ln::LoadError::kScalarMismatch:
                return fmt::format("a {} model, not what this learner computes in",
                                   ln::to_string(info.scalar));
            case ln::LoadError::kParamsDiffer:
                return std::string("parameters differ from the program's");
        }
        return std::string("unknown");
    }();
    const json j = {{"file", path},
                    {"status", std::string(ln::to_string(info.status))},
                    {"reason", reason},
                    {"version", info.version},
                    {"inputs", info.inputs},
                    {"outputs", info.outputs},
                    {"scalar_bytes", info.scalar_bytes},
                    {"scalar", std::string(ln::to_string(info.scalar))},
                    {"samples", info.samples},
                    {"q", info.params.q},
                    {"gamma", info.params.gamma},
                    {"weighting", static_cast<int>(info.params.weighting)},
                    {"divergence_power", info.params.divergence_power},
                    {"bytes", bytes.size()}};
    if (as_json) {
        std::cout << j.dump() << "\n";
    } else if (info.status == ln::LoadError::kOk) {
        fmt::print(
            "{}: solar qHebb model v{}, {} inputs x {} outputs, {}, {} samples, q={}, gamma={}, "
            "weighting {}, divergence power {}, {} bytes\n",
            path, info.version, info.inputs, info.outputs, ln::to_string(info.scalar), info.samples,
            info.params.q, info.params.gamma, static_cast<int>(info.params.weighting),
            info.params.divergence_power, bytes.size());
    } else {
        std::cerr << path << ": refused: " << reason << "\n";
    }
    return info.status == ln::LoadError::kOk ? 0 : 1;
}

}  // namespace

void add_experiment_command(CLI::App& app) {
    auto* exp = app.add_subcommand("experiment", "The learner on tasks with several right answers");
    exp->require_subcommand(1);
    auto o = std::make_shared<ExperimentOptions>();
    auto* fork = exp->add_subcommand("fork", "y = -0.5 or +0.5: qHebb vs RTrees and KNearest");
    fork->add_flag("--json", o->json, "One JSON object on stdout");
    fork->add_option("--out", o->out, "Folder for fork.png and fork.json");
    fork->add_option("--seed", o->seed, "Seed of the data")->capture_default_str();
    fork->add_option("--save-model", o->save_model, "Also write the trained learner to this file");
    fork->callback([o] { exit_code() = run_fork(*o); });
    auto* ik =
        exp->add_subcommand("ik", "2-link arm inverse kinematics: qHebb vs RTrees and KNearest");
    ik->add_flag("--json", o->json, "One JSON object on stdout");
    ik->add_option("--out", o->out, "Folder for ik.png and ik.json");
    ik->add_option("--seed", o->seed, "Seed of the data")->capture_default_str();
    ik->callback([o] { exit_code() = run_ik(*o); });
    auto* steer = exp->add_subcommand(
        "steer", "Offline steering from host_sim frames: each readout vs ridge");
    steer->add_flag("--json", o->json, "One JSON object on stdout");
    steer->add_option("--out", o->out, "Folder for steer.png and steer.json");
    steer->add_option("--seed", o->seed, "Seed of the world")->capture_default_str();
    steer->callback([o] { exit_code() = run_steer(*o); });
}

void add_learner_command(CLI::App& app) {
    auto* learner = app.add_subcommand("learner", "Look inside a trained learner");
    learner->require_subcommand(1);
    struct Options {
        std::string model, part, out, inputs;
    };
    auto o = std::make_shared<Options>();
    auto* show =
        learner->add_subcommand("show", "Linkage matrix and a predicted distribution as PNG");
    show->add_option("MODEL", o->model, "Model file")->required();
    show->add_option("--out", o->out, "Output folder")->required();
    show->add_option("--inputs", o->inputs,
                     "Active inputs as index:value,... (default: the output marginal)");
    show->add_option("--part", o->part,
                     "Of a drive model file (drive.model): steer (default) or throttle");
    show->callback([o] { exit_code() = run_learner_show(o->model, o->part, o->out, o->inputs); });
}

void add_model_command(CLI::App& app) {
    auto* model = app.add_subcommand("model", "Model files");
    model->require_subcommand(1);
    auto path = std::make_shared<std::string>();
    auto part = std::make_shared<std::string>();
    auto as_json = std::make_shared<bool>(false);
    auto* info =
        model->add_subcommand("info", "What a model file holds, or why it is refused (exit 1)");
    info->add_option("FILE", *path, "Model file")->required();
    info->add_flag("--json", *as_json, "One JSON object on stdout");
    info->add_option("--part", *part,
                     "Of a drive model file (drive.model): steer (default) or throttle");
    info->callback([path, part, as_json] { exit_code() = run_model_info(*path, *part, *as_json); });
}

}  // namespace solar::cli
