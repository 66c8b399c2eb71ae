// onav-train: the paper's trainer (spec/METHOD.md).
//   onav-train run --config FILE --out RUN_DIR [--split DIR] [--frames N] [--resume] [--threads N]
//                  [--warm-start CKPT]
//                  [--world-size N --rank R --master HOST:PORT]   (DD-PPO: one process per rank)
//   onav-train demos --config FILE --split DIR --out FILE [--episodes N]   (the oracle's episodes)
//   onav-train eval CKPT --split DIR --out DIR [--config FILE] [--episodes val|train]
//                  [--max-episodes N] [--stop-threshold P | --greedy] [--head H] [--seed S]
//                  [--segmenter FILE] [--threads N]   (a checkpoint on a split, in process)
//   onav-train export CKPT --out FILE [--auxiliary] [--stop-threshold P [--chosen TEXT]]
//   onav-train average CKPT CKPT... --out FILE   (the mean of the policies' weights, an export)
//   onav-train plot RUN_DIR [--out FILE.png]
//   onav-train segmenter --split DIR --out FILE [--backbone 18|34|50] [--base-channels C]
//                  [--input-width W --input-height H] [--views N] [--epochs E] [--resume] ...                   (RedNet on views of the train scenes)
//   onav-train segmenter-eval --checkpoint FILE --split DIR [--part val] [--views N] [--out JSON]
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "agent/policy/threads.h"
#include "common/check.h"
#include "common/log.h"
#include "trainer/average.h"
#include "trainer/config.h"
#include "trainer/evaluation.h"
#include "trainer/segmenter.h"
#include "trainer/trainer.h"
#include "trainer/vector_env.h"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

namespace fs = std::filesystem;

// metrics.jsonl -> a table gnuplot reads, then gnuplot draws the curves to a PNG
int plot(const std::string& run_dir, std::string out) {
  const fs::path metrics = fs::path(run_dir) / "metrics.jsonl";
  std::ifstream in(metrics);
  if (!in) throw onav::Error(metrics.string() + ": no metrics to plot");
  if (out.empty()) out = (fs::path(run_dir) / "curves.png").string();
  const fs::path table = fs::path(run_dir) / "curves.tsv";
  std::pair<const char*, const char*> x_axis;  // the x column (gnuplot's using) and its label
  const std::vector<std::string> columns = {"frames", "episode_success", "episode_spl", "loss_value", "loss_policy",
                                            "entropy", "reward_exploration", "frames_per_s",
                                            "eval_success", "eval_spl", "reward_distance"};
  {
    std::ofstream t(table);
    std::string line;
    int rows = 0;
    double last_frames = 0;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      const nlohmann::json j = nlohmann::json::parse(line);
      for (size_t c = 0; c < columns.size(); ++c) {
        const auto it = j.find(columns[c]);
        t << (c ? "\t" : "");
        if (it == j.end() || it->is_null()) t << "NaN";
        else t << it->get<double>();
      }
      t << "\n";
      ++rows;
      if (const auto f = j.find("frames"); f != j.end() && f->is_number()) last_frames = f->get<double>();
    }
    if (rows == 0) throw onav::Error(metrics.string() + ": no updates to plot");
    // six-digit frame counts overlap as tick labels on a third of the width: thousands instead
    x_axis = last_frames >= 10000 ? std::pair{"($1/1000)", "thousand frames"} : std::pair{"1", "frames"};
  }
  const fs::path script = fs::path(run_dir) / "curves.gp";
  {
    std::ofstream g(script);
    g << "set terminal pngcairo size 1400,900 noenhanced\n";
    g << "set output '" << out << "'\n";
    // the title: the run directory's name (its full path says where it was, not what it is)
    fs::path name = fs::path(run_dir).lexically_normal();
    if (name.filename().empty()) name = name.parent_path();  // "RUN/"
    g << "set datafile missing 'NaN'\nset multiplot layout 2,3 title '" << name.filename().string()
      << "'\nset xlabel '" << x_axis.second << "'\n";
    // each panel: a column of the table as lines, and for some a second series beside it (the
    // evaluations' success and SPL on val as points; the distance term where a run has it)
    struct Panel {
      int col;
      const char *title, *first;
      int second;
      const char* second_style;
    };
    const std::vector<Panel> panels = {{2, "success", "title 'train'", 9, "linespoints title 'val'"},
                                       {3, "SPL", "title 'train'", 10, "linespoints title 'val'"},
                                       {4, "value loss", "notitle", 0, ""},
                                       {5, "policy loss", "notitle", 0, ""},
                                       {6, "entropy", "notitle", 0, ""},
                                       {7, "reward a step", "title 'exploration'", 11, "lines title 'distance'"}};
    for (const Panel& p : panels) {
      g << "set title '" << p.title << "'\nplot '" << table.string() << "' using " << x_axis.first << ":" << p.col
        << " with lines " << p.first;
      if (p.second) g << ", '' using " << x_axis.first << ":" << p.second << " with " << p.second_style;
      g << "\n";
    }
    g << "unset multiplot\n";
  }
  const std::string cmd = "gnuplot '" + script.string() + "'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0)
    throw onav::Error("gnuplot failed (exit " + std::to_string(rc) + "; is gnuplot installed? scripts/setup installs it)");
  std::printf("%s\n", out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"onav-train: trains the paper's agent (spec/METHOD.md)"};
  app.require_subcommand(1);

  std::string config_path, out, split;
  int64_t frames = -1;
  int threads = -1;
  bool resume = false, quiet = false;
  CLI::App* run = app.add_subcommand("run", "train a policy");
  run->add_option("--config", config_path, "a YAML configuration (trainer/configs/)")->required();
  run->add_option("--out", out, "the run directory")->required();
  run->add_option("--split", split, "a directory written by onav-dataset split (overrides run.split)");
  run->add_option("--frames", frames, "environment frames to train for (overrides run.frames)");
  run->add_flag("--resume", resume, "continue from the run directory's latest checkpoint");
  run->add_option("--threads", threads, "libtorch CPU threads (overrides run.threads)");
  std::string warm_start;
  run->add_option("--warm-start", warm_start, "a checkpoint to start from (overrides run.warm_start)");
  run->add_flag("--quiet", quiet, "no progress line");
  int rank = 0, world_size = 1;
  std::string master = "127.0.0.1:29500";
  run->add_option("--world-size", world_size, "DD-PPO: how many worker processes train together")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  run->add_option("--rank", rank, "DD-PPO: this worker's rank, 0 .. world size - 1 (rank 0 writes the run)")
      ->capture_default_str();
  run->add_option("--master", master, "DD-PPO: HOST:PORT where rank 0 listens")->capture_default_str();

  std::string demos_config, demos_split, demos_out;
  int demos_episodes = -1;
  CLI::App* dem = app.add_subcommand("demos", "record the A* oracle's episodes of a split's train episodes (poses and actions)");
  dem->add_option("--config", demos_config, "the training configuration (its actions, step limit)")->required();
  dem->add_option("--split", demos_split, "a directory written by onav-dataset split")->required();
  dem->add_option("--out", demos_out, "the demonstrations file to write (JSON lines)")->required();
  dem->add_option("--episodes", demos_episodes, "the first N train episodes (all when < 0)")->capture_default_str();

  // onav-train eval: the checkpoint's own configuration (or --config's), these keys overridden
  struct {
    std::string checkpoint, split, out, config, episodes, head, segmenter;
    int max_episodes = -2, max_steps = -1, threads = 1;
    double stop_threshold = -1;
    bool greedy = false;
    int64_t seed = -1;
  } ev;
  CLI::App* evc = app.add_subcommand(
      "eval", "play a checkpoint on a split's val (or train) episodes in process, into an ordinary run directory");
  evc->add_option("checkpoint", ev.checkpoint, "a trainer or exported policy checkpoint")->required();
  evc->add_option("--split", ev.split, "a directory written by onav-dataset split")->required();
  evc->add_option("--out", ev.out, "the run directory to write (a stopped evaluation there resumes)")->required();
  evc->add_option("--config", ev.config, "a YAML configuration to play by (default: the checkpoint's own)");
  evc->add_option("--episodes", ev.episodes, "val or train (eval.episodes)")->check(CLI::IsMember({"val", "train"}));
  evc->add_option("--max-episodes", ev.max_episodes, "the first N episodes, -1 all (eval.max_episodes)");
  evc->add_option("--max-steps", ev.max_steps, "the step limit (eval.max_steps)");
  evc->add_option("--stop-threshold", ev.stop_threshold, "STOP iff its probability is at least P (eval.stop_threshold)")
      ->check(CLI::Range(0.0, 1.0));
  evc->add_flag("--greedy", ev.greedy, "argmax actions (eval.greedy)");
  evc->add_option("--head", ev.head, "the head that plays (eval.head)")->check(CLI::IsMember({"auto", "act", "tether"}));
  evc->add_option("--seed", ev.seed, "the seed of the sampled actions (run.seed)");
  evc->add_option("--segmenter", ev.segmenter, "challenge mode: this segmenter's semantics (run.semantics: predicted)");
  evc->add_option("--threads", ev.threads, "libtorch CPU threads")->capture_default_str()->check(CLI::Range(1, 256));

  std::string checkpoint, export_out;
  CLI::App* exp = app.add_subcommand("export", "write a checkpoint's policy (or segmenter) alone, without optimiser state: what onav-agent needs");
  exp->add_option("checkpoint", checkpoint, "a trainer checkpoint")->required();
  exp->add_option("--out", export_out, "the checkpoint to write")->required();
  bool export_auxiliary = false;
  exp->add_flag("--auxiliary", export_auxiliary,
                "keep the policy's auxiliary modules too (a later stage warm-started from it keeps them)");
  double export_stop_threshold = 0;
  std::string export_chosen;
  CLI::Option* export_threshold = exp->add_option(
      "--stop-threshold", export_stop_threshold,
      "record this play rule in the export (STOP iff its probability >= P): onav-agent play uses it unless told otherwise");
  export_threshold->check(CLI::Range(0.0, 1.0));
  exp->add_option("--chosen", export_chosen, "how the recorded --stop-threshold was chosen, in words")
      ->needs(export_threshold);

  std::vector<std::string> average_in;
  std::string average_out;
  CLI::App* avg = app.add_subcommand(
      "average", "write the mean of policy checkpoints' weights (a run's last checkpoints: Polyak averaging) as an export");
  avg->add_option("checkpoints", average_in, "two or more policy checkpoints of one architecture")->required();
  avg->add_option("--out", average_out, "the checkpoint to write")->required();

  std::string plot_dir, plot_out;
  CLI::App* pl = app.add_subcommand("plot", "draw a run's curves to a PNG (gnuplot)");
  pl->add_option("run_dir", plot_dir, "the run directory")->required();
  pl->add_option("--out", plot_out, "the PNG (default RUN_DIR/curves.png)");

  onav::trainer::SegmenterTrainOptions seg;
  int seg_threads = 2;
  CLI::App* sg = app.add_subcommand("segmenter", "train the RedNet segmenter on views of a split's train scenes");
  sg->add_option("--split", seg.views.split, "a directory written by onav-dataset split")->required();
  sg->add_option("--out", seg.out, "the segmenter checkpoint to write (and to continue with --resume)")->required();
  sg->add_option("--backbone", seg.net.backbone_depth, "ResNet depth of both encoders")
      ->capture_default_str()
      ->check(CLI::IsMember({18, 34, 50}));
  sg->add_option("--base-channels", seg.net.base_channels, "the encoders' first width (16..64, a multiple of 8)")
      ->capture_default_str();
  sg->add_option("--input-width", seg.net.input_width, "the width the network segments at (views are resized to it)")
      ->capture_default_str();
  sg->add_option("--input-height", seg.net.input_height, "the height the network segments at")->capture_default_str();
  sg->add_option("--views", seg.views.views, "distinct views")->capture_default_str()->check(CLI::Range(1, 10000000));
  sg->add_option("--epochs", seg.epochs, "passes over the views")->capture_default_str()->check(CLI::Range(1, 100000));
  sg->add_option("--batch", seg.batch, "views per update")->capture_default_str()->check(CLI::Range(1, 1024));
  sg->add_option("--lr", seg.lr, "Adam's learning rate")->capture_default_str()->check(CLI::PositiveNumber);
  sg->add_option("--void-weight", seg.void_weight, "the loss weight of void pixels")->capture_default_str()->check(CLI::PositiveNumber);
  sg->add_option("--width", seg.views.width, "view width, pixels")->capture_default_str();
  sg->add_option("--height", seg.views.height, "view height, pixels")->capture_default_str();
  sg->add_option("--seed", seg.views.seed, "the views' and the weights' seed")->capture_default_str();
  sg->add_option("--part", seg.views.part, "the split's part the views come from")->capture_default_str();
  sg->add_option("--checkpoint-every", seg.checkpoint_every, "images between checkpoints")->capture_default_str()->check(CLI::Range(1, 100000000));
  sg->add_flag("--resume", seg.resume, "continue the checkpoint --out names");
  sg->add_option("--threads", seg_threads, "libtorch CPU threads")->capture_default_str()->check(CLI::Range(1, 256));

  onav::trainer::SegmenterViews eval_views;
  eval_views.part = "val";
  eval_views.views = 200;
  eval_views.seed = 1;
  std::string eval_checkpoint, eval_out;
  CLI::App* se = app.add_subcommand("segmenter-eval", "score a segmenter on views of a split's val scenes: mIoU, recall, precision");
  se->add_option("--checkpoint", eval_checkpoint, "a segmenter checkpoint")->required();
  se->add_option("--split", eval_views.split, "a directory written by onav-dataset split")->required();
  se->add_option("--part", eval_views.part, "the split's part the views come from")->capture_default_str();
  se->add_option("--views", eval_views.views, "views")->capture_default_str()->check(CLI::Range(1, 10000000));
  se->add_option("--width", eval_views.width, "view width, pixels")->capture_default_str();
  se->add_option("--height", eval_views.height, "view height, pixels")->capture_default_str();
  se->add_option("--seed", eval_views.seed, "the views' seed")->capture_default_str();
  se->add_option("--out", eval_out, "write the scores as JSON here and as markdown beside it (.md)");
  se->add_option("--threads", seg_threads, "libtorch CPU threads")->capture_default_str()->check(CLI::Range(1, 256));

  CLI11_PARSE(app, argc, argv);
  const auto passive_threads = [&](int n) {
    // libgomp reads its wait policy at load: re-execute with it set when more than one thread runs
    if (n > 1 && !onav::policy::openmp_waits_passively()) {
      ::setenv(onav::policy::kOmpWaitPolicyVariable, onav::policy::kOmpWaitPolicyValue, 1);
      ::execv("/proc/self/exe", argv);
      throw onav::Error(std::string("cannot re-execute with OMP_WAIT_POLICY=passive: ") + std::strerror(errno));
    }
    onav::policy::configure_cpu_threads(n);
  };
  try {
    if (app.got_subcommand(sg)) {
      passive_threads(seg_threads);
      std::signal(SIGINT, on_signal);
      std::signal(SIGTERM, on_signal);
      seg.stop = &g_stop;
      const onav::trainer::SegmenterTrainSummary s = onav::trainer::train_segmenter(
          seg, onav::Log::standard(), [](const std::string& line) { std::fprintf(stderr, "onav-train: %s\n", line.c_str()); });
      std::printf("images %lld seconds %.0f images_per_s %.3f loss %.4f checkpoint %s%s\n",
                  static_cast<long long>(s.images), s.seconds, s.images_per_s, s.last_loss, seg.out.c_str(),
                  s.stopped ? " (stopped by a signal)" : "");
      return 0;
    }
    if (app.got_subcommand(se)) {
      passive_threads(seg_threads);
      const onav::trainer::SegmenterScores s = onav::trainer::evaluate_segmenter(
          eval_checkpoint, eval_views, onav::Log::standard(),
          [](const std::string& line) { std::fprintf(stderr, "onav-train: %s\n", line.c_str()); });
      const std::string md = onav::trainer::to_markdown(s);
      if (!eval_out.empty()) {
        std::ofstream(eval_out) << onav::trainer::to_json(s) << "\n";
        std::ofstream(fs::path(eval_out).replace_extension(".md")) << md;
      }
      std::fputs(md.c_str(), stdout);
      return 0;
    }
    if (app.got_subcommand(evc)) {
      passive_threads(ev.threads);
      std::signal(SIGINT, on_signal);
      std::signal(SIGTERM, on_signal);
      onav::trainer::TrainConfig c = onav::trainer::evaluation_config(ev.checkpoint, ev.config);
      if (!ev.episodes.empty()) c.eval.episodes = ev.episodes;
      if (ev.max_episodes != -2) c.eval.max_episodes = ev.max_episodes;
      if (ev.max_steps >= 0) c.eval.max_steps = ev.max_steps;
      if (ev.stop_threshold >= 0) c.eval.stop_threshold = ev.stop_threshold;
      if (ev.greedy) c.eval.greedy = true;
      if (!ev.head.empty()) c.eval.head = ev.head;
      if (ev.seed >= 0) c.seed = static_cast<uint64_t>(ev.seed);
      if (!ev.segmenter.empty()) c.semantics = "predicted", c.segmenter = ev.segmenter;
      onav::trainer::check(c, "onav-train eval's options");
      const onav::trainer::EvalResult r =
          onav::trainer::evaluate_checkpoint(ev.checkpoint, ev.split, ev.out, c, onav::Log::standard(), &g_stop);
      if (!r.complete) {
        std::fprintf(stderr, "onav-train: stopped by a signal; the same command resumes %s\n", ev.out.c_str());
        return 3;
      }
      std::printf("episodes %zu failed %zu success %.4f spl %.4f softspl %.4f frames %lld seconds %.0f run %s\n",
                  r.episodes, r.failed, r.success, r.spl, r.softspl, static_cast<long long>(r.frames), r.seconds,
                  ev.out.c_str());
      return 0;
    }
    if (app.got_subcommand(dem)) {
      const onav::trainer::TrainConfig config = onav::trainer::load_config(demos_config);
      const std::vector<onav::trainer::Demo> demos = onav::trainer::record_demos(
          config, demos_split, demos_out, demos_episodes, onav::Log::standard(),
          [](const std::string& line) { std::fprintf(stderr, "onav-train: %s\n", line.c_str()); });
      double success = 0, steps = 0;
      for (const onav::trainer::Demo& d : demos) success += d.success, steps += static_cast<double>(d.actions.size());
      std::printf("demonstrations %zu frames %.0f success %.3f file %s\n", demos.size(), steps,
                  demos.empty() ? 0.0 : success / static_cast<double>(demos.size()), demos_out.c_str());
      return 0;
    }
    if (app.got_subcommand(run)) {
      onav::trainer::TrainConfig config = onav::trainer::load_config(config_path, warm_start);
      const int n = threads > 0 ? threads : config.threads;
      // libgomp reads its wait policy at load: re-execute with it set when more than one
      // thread runs (onav-agent does the same)
      if (n > 1 && !onav::policy::openmp_waits_passively()) {
        ::setenv(onav::policy::kOmpWaitPolicyVariable, onav::policy::kOmpWaitPolicyValue, 1);
        ::execv("/proc/self/exe", argv);
        throw onav::Error(std::string("cannot re-execute with OMP_WAIT_POLICY=passive: ") + std::strerror(errno));
      }
      std::signal(SIGINT, on_signal);
      std::signal(SIGTERM, on_signal);
      onav::trainer::RunOptions options;
      options.out = out;
      options.split = split;
      options.frames = frames;
      options.threads = threads;
      options.warm_start = warm_start;
      options.resume = resume;
      options.progress = !quiet;
      options.stop = &g_stop;
      options.rank = rank;
      options.world_size = world_size;
      options.master = master;
      const onav::trainer::RunSummary s = onav::trainer::train(config, options, onav::Log::standard());
      std::printf("%supdates %lld frames %lld frames_per_s %.2f checkpoint %s weights_sha256 %s%s\n",
                  world_size > 1 ? ("rank " + std::to_string(rank) + " ").c_str() : "",
                  static_cast<long long>(s.updates), static_cast<long long>(s.frames), s.frames_per_second,
                  s.last_checkpoint.c_str(), s.weights_sha256.c_str(), s.stopped ? " (stopped by a signal)" : "");
      return 0;
    }
    if (app.got_subcommand(exp)) {
      onav::trainer::export_checkpoint(checkpoint, export_out, export_auxiliary, export_stop_threshold, export_chosen);
      std::printf("%s\n", export_out.c_str());
      return 0;
    }
    if (app.got_subcommand(avg)) {
      const onav::trainer::AveragedCheckpoint a = onav::trainer::average_checkpoints(average_in, average_out);
      std::printf("checkpoints %zu frames %lld weights_sha256 %s file %s\n", a.checkpoints,
                  static_cast<long long>(a.frames), a.weights_sha256.c_str(), average_out.c_str());
      return 0;
    }
    if (app.got_subcommand(pl)) return plot(plot_dir, plot_out);
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-train: %s\n", e.what());
    return 2;
  }
  return 1;
}
