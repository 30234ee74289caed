// `solar`: the host command line of solar (channels, sim, experiment, model, learner, replay,
// fxcompare, dataset, track, bench).
#include <CLI/CLI.hpp>

#include "channels_cmd.hpp"
#include "experiment_cmd.hpp"
#include "fxcompare_cmd.hpp"
#include "peers_cmd.hpp"
#include "replay_cmd.hpp"
#include "sim_cmd.hpp"
#include "track_cmd.hpp"

int main(int argc, char** argv) {
    CLI::App app{"solar: online-learning road follower for a camera-driven RC car (host tools)"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "solar 0.1.0");
    solar::cli::add_channels_command(app);
    solar::cli::add_sim_command(app);
    solar::cli::add_experiment_command(app);
    solar::cli::add_model_command(app);
    solar::cli::add_learner_command(app);
    solar::cli::add_replay_command(app);
    solar::cli::add_fxcompare_command(app);
    solar::cli::add_dataset_command(app);
    solar::cli::add_track_command(app);
    auto* bench =
        app.add_subcommand("bench", "Benchmarks that write reports (JSON, Markdown, PNG)");
    bench->require_subcommand(1);
    solar::cli::add_peers_command(*bench);
    solar::cli::add_track_bench_command(*bench);
    CLI11_PARSE(app, argc, argv);
    return solar::cli::exit_code();
}
