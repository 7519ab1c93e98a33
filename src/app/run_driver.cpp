#include "talus/app/run_driver.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <sstream>

#include "run_lock.hpp"
#include "talus/core/archive.hpp"
#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/core/files.hpp"
#include "talus/core/json.hpp"
#include "talus/core/log.hpp"
#include "talus/core/timer.hpp"
#include "talus/domain/decomposition.hpp"
#include "talus/io/checkpoint.hpp"
#include "talus/io/h5md_writer.hpp"
#include "talus/parallel/environment.hpp"
#include "talus/problem/problem_file.hpp"
#include "talus/protocols/preparation.hpp"
#include "talus/protocols/registry.hpp"
#include "talus/scenes/build.hpp"
#include "talus/solver/methods.hpp"

namespace talus::app {

namespace fs = std::filesystem;
using io::Checkpoints;
using io::H5mdWriter;
using io::OutputInfo;
using protocols::read_scene;

namespace {

/// Steps between the ranks' agreements on signals and time-due checkpoints (run_scene).
constexpr std::int64_t kPollSteps = 10;
std::atomic<int> g_stop_signal{0};
std::atomic<int> g_checkpoint_signal{0};
extern "C" void on_stop_signal(int sig) {
  g_stop_signal.store(sig);
  std::signal(sig, SIG_DFL);  // a second one ends the process at once
}
extern "C" void on_checkpoint_signal(int sig) {
  g_checkpoint_signal.store(sig);
}

/// Where a run's checkpoints go: <output dir>/<stem>.checkpoint.
fs::path checkpoint_folder(const fs::path& out_file) {
  return out_file.parent_path() / (out_file.stem().string() + ".checkpoint");
}

void state_header(core::Archive& ar, std::uint64_t scene_hash) {
  ar.tag("talus run state");
  std::uint64_t h = scene_hash;
  ar(h);
  if (h != scene_hash)
    throw RuntimeError(
        "the checkpoint belongs to another scene (the resolved scene, --set options "
        "included, differs from the one it was written for)");
}

/// The driver's own running totals, carried over a restart.
struct RunCounters {
  std::int64_t total_sweeps = 0;
  double wall_seconds = 0;  ///< of the attempts before this one (observables' wall_seconds)
};

/// The state of a run between two steps, in one archive: the scene it belongs to, the
/// simulation, the decomposition, the protocol and the driver's own counters. The output
/// file's bookkeeping follows (saved by the writer, loaded by its resume constructor).
/// `saved_ranks`: the rank count of a loaded checkpoint (the decomposition's section is
/// there when it was > 1, and is loaded only at the same rank count).
void run_state(core::Archive& ar, std::uint64_t scene_hash, solver::Simulation& sim,
               domain::Decomposition* decomposition, protocols::Protocol* protocol,
               RunCounters& counters, int saved_ranks = 0) {
  state_header(ar, scene_hash);
  sim.checkpoint(ar);
  const int size = decomposition ? decomposition->size() : 1;
  if (!ar.loading() || saved_ranks == size) {
    if (decomposition) decomposition->checkpoint(ar);
  } else if (saved_ranks > 1) {
    domain::Decomposition::skip_checkpoint(ar);
  }
  if (protocol) protocol->checkpoint(ar);
  ar(counters.total_sweeps, counters.wall_seconds);
}

/// A restart at another rank count: every rank merges the disks and contacts of every saved
/// rank's state (the first one loaded by run_state), then the decomposition takes its share.
void merge_states(const std::vector<std::vector<char>>& states, std::uint64_t scene_hash,
                  solver::Simulation& sim, domain::Decomposition* decomposition, int rank) {
  for (std::size_t k = 1; k < states.size(); ++k) {
    core::Archive ar(states[k]);
    state_header(ar, scene_hash);
    sim.merge_checkpoint(ar);
  }
  sim.finish_merge(rank == 0);
  if (decomposition) decomposition->adopt(sim);
}

/// Where --save-problem writes step k's problem: next to the output file.
fs::path problem_path(const fs::path& out_file, long long k) {
  std::ostringstream name;
  name << out_file.stem().string() << ".problem" << k << ".h5";
  return out_file.parent_path() / name.str();
}

std::string format_seconds(double s) {
  std::ostringstream os;
  if (s < 0 || !std::isfinite(s)) return "?";
  const long t = static_cast<long>(s + 0.5);
  if (t >= 3600)
    os << t / 3600 << "h" << std::setw(2) << std::setfill('0') << (t % 3600) / 60 << "m";
  else if (t >= 60)
    os << t / 60 << "m" << std::setw(2) << std::setfill('0') << t % 60 << "s";
  else
    os << std::fixed << std::setprecision(2) << s << "s";
  return os.str();
}

void report_input_error(const InputError& e) {
  for (const auto& d : e.diagnostics()) log::error(d.format());
  std::ostringstream os;
  os << e.diagnostics().size() << " problem(s) in the input; nothing was run or written";
  log::error(os.str());
}

std::string default_output_dir(const std::string& scene) {
  return (fs::path("out") / fs::path(scene).stem()).string();
}

/// Whether the run would replace results it may not: an existing output file, but for
/// --overwrite and for a restart, which may replace the partial file a stopped attempt left
/// (the checkpoint holds all of it up to its step, and the continued run rewrites it only when
/// it closes).
bool output_taken(const fs::path& out_file, const RunOptions& options) {
  return fs::exists(out_file) && !options.overwrite &&
         !(options.restart && Checkpoints::exist(checkpoint_folder(out_file).string()));
}

std::string output_taken_message(const fs::path& out_file) {
  return "output file " + out_file.string() +
         " exists; talus does not replace results: pass --overwrite or choose another folder "
         "with -o";
}

}  // namespace

int check_scene(const RunOptions& options, parallel::Comm comm) {
  (void)comm;
  try {
    const scenes::SceneSpec spec = read_scene(options.scene_path, options.overrides);
    // A scene without a test, or whose test's prepared file is not made yet, is checked as
    // `talus prepare` would run it.
    const std::string product = protocols::preparation_product(spec);
    const bool unprepared = protocols::has_test(spec) && !product.empty() && !fs::exists(product);
    if (unprepared && !options.prepare)
      log::info("the test needs " + product +
                ", not made yet: checking the preparation (`talus prepare` makes it)");
    const bool prepare =
        options.prepare || unprepared || (!protocols::has_test(spec) && !product.empty());
    const protocols::ProtocolRun run = protocols::make_protocol_run(spec, prepare, 0, 1);
    const scenes::RunPlan& plan = run.plan;
    const auto& sim = *plan.simulation;
    std::ostringstream os;
    os << options.scene_path << ": ok: " << sim.disks().n_local() << " disks, "
       << sim.walls().size() << " walls, ";
    if (run.protocol) {
      os << "protocol '" << run.protocol->name() << "'";
      if (plan.n_steps != std::numeric_limits<std::int64_t>::max())
        os << " (at most " << plan.n_steps << " steps)";
      os << ", steps of ";
    } else
      os << plan.n_steps << " steps of ";
    os << sim.step_settings().dt << " s, kernel '" << sim.kernel_name() << "'";
    log::info(os.str());
    return 0;
  } catch (const InputError& e) {
    report_input_error(e);
    return 2;
  }
}

/// Steps between two contact snapshots: output.contacts_every, or frame_every when 0.
std::int64_t contact_snapshot_every(const scenes::OutputSpec& out) {
  return out.contacts_every > 0 ? out.contacts_every : out.frame_every;
}

/// Writes the protocol's summary (protocols::Summary), if it has one, as JSON in the output
/// folder through write-then-rename. Returns "" or an error message. Rank 0 only.
std::string write_summary(const protocols::Protocol& protocol, const protocols::RunFiles& files) {
  std::optional<protocols::Summary> summary = protocol.summary();
  if (!summary) return "";
  core::Json doc = core::Json::object();
  doc.set("talus_version", talus::version_string())
      .set("scene", files.scene_file)
      .set("command_line", files.command_line)
      .append(std::move(summary->fields));
  const std::string name =
      summary->file.empty() ? files.output_stem + ".summary.json" : summary->file;
  try {
    core::write_text_atomically((fs::path(files.output_dir) / name).string(), doc.document());
  } catch (const RuntimeError& e) {
    return e.what();
  }
  return "";
}

/// Steps of the force window of the contact snapshots (output.contacts_average / dt,
/// rounded, at least 1); a window longer than the steps between two snapshots is an input
/// error.
std::int64_t force_window_steps(const scenes::RunPlan& plan) {
  const auto& out = plan.output;
  if (!(out.contacts_average > 0)) return 1;
  const double dt = plan.simulation->step_settings().dt;
  const auto k = std::max<std::int64_t>(1, std::llround(out.contacts_average / dt));
  const std::int64_t every = contact_snapshot_every(out);
  if (every > 0 && k > every) {
    std::ostringstream os;
    os << "output.contacts_average = " << out.contacts_average << " s is " << k
       << " steps of solver.dt = " << dt << " s, more than the " << every
       << " steps between two contact snapshots (output.contacts_every"
       << (out.contacts_every > 0 ? "" : ", here frame_every") << "): shorten it or write "
       << "the snapshots less often";
    throw InputError(os.str());
  }
  return k;
}

void install_signal_handlers() {
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  std::signal(SIGUSR1, on_checkpoint_signal);
}

int run_scene(const RunOptions& options, parallel::Comm comm) {
  const int rank = parallel::rank(comm), size = parallel::size(comm);
  scenes::SceneSpec spec;
  protocols::ProtocolRun run;
  fs::path out_file;
  std::int64_t window_steps = 1;  // steps a contact snapshot averages its forces over
  try {
    spec = read_scene(options.scene_path, options.overrides);
    if (const std::string product = protocols::preparation_product(spec);
        options.prepare && !product.empty() && fs::exists(product) && !options.overwrite)
      throw InputError("prepared file " + product +
                       " exists; talus does not replace it: pass --overwrite or change " +
                       protocols::preparation_product_key(spec));
    run = protocols::make_protocol_run(spec, options.prepare, rank, size);
    if (const auto method = solver::find_method(spec.solver.method)) {
      if (!method->parallel && size > 1)
        throw InputError(options.scene_path + ": solver.method = \"" + spec.solver.method +
                         "\" runs on one rank only (this run has " + std::to_string(size) +
                         "): run it serially or set solver.method = \"nlgs\"");
      if (method->method == solver::Method::apgd && run.plan.simulation->laws().any_restitution())
        throw InputError(options.scene_path +
                         ": solver.method = \"apgd\": the scene has a law with restitution_n > 0, "
                         "whose impacts from an open gap are not a convex set of impulses; set "
                         "solver.method = \"nlgs\"");
    }
    window_steps = force_window_steps(run.plan);
    // The disk list of the scene is not needed any more: free it before the run.
    std::vector<scenes::DiskSpec>().swap(spec.file_disks);
    std::vector<scenes::DiskSpec>().swap(spec.disks);
    const std::string dir =
        options.output_dir.empty() ? default_output_dir(options.scene_path) : options.output_dir;
    out_file =
        run.output_path.empty() ? fs::path(dir) / run.plan.output.file : fs::path(run.output_path);
    if (output_taken(out_file, options)) throw InputError(output_taken_message(out_file));
    if (options.checkpoint_minutes < 0 || !std::isfinite(options.checkpoint_minutes) ||
        options.checkpoint_steps < 0)
      throw InputError("--checkpoint-minutes and --checkpoint-steps must be >= 0");
    if (!options.save_problem_steps.empty()) {
      std::ostringstream os;
      if (size > 1)
        os << "--save-problem needs a serial run (1 rank, not " << size
           << "): a rank's share is not the whole problem";
      else if (run.plan.simulation->laws().any_restitution())
        os << "--save-problem: the scene has a law with restitution_n > 0, whose impacts from "
              "an open gap a problem file does not hold";
      for (long long k : options.save_problem_steps) {
        const fs::path pf = problem_path(out_file, k);
        if (!os.str().empty()) break;
        if (k < 1 || k > run.plan.n_steps)
          os << "--save-problem: step " << k << " is not in 1.." << run.plan.n_steps;
        else if (fs::exists(pf) && !options.overwrite)
          os << "problem file " << pf.string()
             << " exists; talus does not replace it: pass --overwrite";
      }
      if (!os.str().empty()) throw InputError(os.str());
    }
  } catch (const InputError& e) {
    report_input_error(e);
    return 2;
  }

  // The output's lock (run_lock.hpp), taken by rank 0 before anything is written and held
  // to the end (released by its destructor, or before an abort): a second run into the same
  // output is refused, exit 1, and touches nothing of the first.
  RunLock lock;
  {
    int code = 0;
    std::string message, warning;
    if (rank == 0) {
      std::error_code ec;
      if (out_file.has_parent_path()) fs::create_directories(out_file.parent_path(), ec);
      if (ec) {
        code = 1;
        message =
            "cannot create output folder " + out_file.parent_path().string() + ": " + ec.message();
      } else if (message = lock.acquire(out_file.string(), warning); !message.empty()) {
        code = 1;
      } else if (output_taken(out_file, options)) {
        // Written by a run that ended between the check above and the lock.
        code = 2;
        message = output_taken_message(out_file);
      }
    }
    if (!warning.empty()) log::warning(warning);
    int head[2] = {code, static_cast<int>(message.size())};
    parallel::broadcast(head, 2, comm);
    if (head[0] != 0) {
      if (rank == 0) log::error(message);
      if (head[0] == 2 && rank == 0)
        log::error("1 problem(s) in the input; nothing was run or written");
      return head[0];
    }
  }

  scenes::RunPlan& plan = run.plan;
  protocols::Protocol* protocol = run.protocol.get();
  solver::Simulation& sim = *plan.simulation;
  sim.set_force_windows(window_steps, contact_snapshot_every(plan.output));
  if (spec.solver.lost_disks == "stop") {
    // The scene's extent at the start (every rank's disks and the walls), enlarged by its
    // larger side on every side: a disk beyond it is lost (Simulation::set_lost_region). From
    // the scene, not from a checkpoint: the same region when a run is continued.
    const auto [lo, hi] = sim.extent();
    double b[4] = {-lo.x(), -lo.y(), hi.x(), hi.y()};
    if (size > 1) parallel::max_in_place(b, 4, comm);
    const Vec2 glo(-b[0], -b[1]), ghi(b[2], b[3]);
    if (glo.x() <= ghi.x() && glo.y() <= ghi.y()) {
      const double margin = std::max(ghi.x() - glo.x(), ghi.y() - glo.y());
      sim.set_lost_region(glo - Vec2(margin, margin), ghi + Vec2(margin, margin));
    }
  }
  std::unique_ptr<domain::Decomposition> decomposition;
  // Outside the try block: on a failure in a parallel run the job is aborted before the
  // writer's destructor could enter a collective close that the other ranks never reach.
  std::unique_ptr<H5mdWriter> writer_holder;
  try {
    if (size > 1) {
      decomposition = std::make_unique<domain::Decomposition>(
          comm, domain::DecompositionSettings{plan.parallel.imbalance_threshold,
                                              static_cast<int>(plan.parallel.check_every)});
      decomposition->distribute(sim);
    }
    if (protocol) protocol->start(sim);
    if (!options.save_problem_steps.empty()) {
      sim.set_problem_hook([&options, &out_file](const solver::Simulation& s,
                                                 const contacts::ContactList& list,
                                                 const solver::SolverBodies& bodies) {
        const long long k = s.step_index() + 1;
        const auto& want = options.save_problem_steps;
        if (std::find(want.begin(), want.end(), k) == want.end()) return;
        problem::ContactProblem p = problem::capture(s, list, bodies);
        p.source = options.scene_path;
        const fs::path pf = problem_path(out_file, k);
        problem::write_problem(pf.string(), p);
        std::ostringstream os;
        os << "step " << k << ": contact problem (" << p.n_contacts() << " contacts, "
           << p.n_bodies() << " bodies) saved to " << pf.string();
        log::info(os.str());
      });
    }
    std::error_code ec;
    if (out_file.has_parent_path()) fs::create_directories(out_file.parent_path(), ec);
    if (ec)
      throw RuntimeError("cannot create output folder " + out_file.parent_path().string() + ": " +
                         ec.message());

    OutputInfo info;
    info.path = out_file.string();
    info.scene_text = spec.resolved_text;
    info.scene_file = options.scene_path;
    info.command_line = options.command_line;
    info.kernel = sim.kernel_name();
    for (const auto& w : sim.walls()) info.wall_names.push_back(w.name());
    if (!run.material_names.empty())
      info.material_names = run.material_names;
    else
      for (const auto& m : spec.materials) info.material_names.push_back(m.name);
    if (protocol)
      for (const protocols::DiskField& df : protocol->disk_fields())
        info.disk_fields.emplace_back(df.name, df.unit);
    info.dt = sim.step_settings().dt;
    info.periodic_x = sim.box().periodic();
    info.x_min = sim.box().x_min();
    info.x_max = sim.box().x_min() + sim.box().length();
    const auto disk_fields = [&] {
      return protocol ? protocol->disk_field_values(sim) : std::vector<std::vector<double>>{};
    };
    Checkpoints checkpoints(checkpoint_folder(out_file).string(), comm);
    const std::uint64_t scene_hash =
        core::fnv1a(spec.resolved_text.data(), spec.resolved_text.size());
    RunCounters counters;
    std::int64_t resumed_step = -1;
    if (options.restart) {
      std::vector<std::vector<char>> states;
      resumed_step = checkpoints.restore(states, out_file.string() + ".tmp");
      if (resumed_step >= 0) {
        const int saved = checkpoints.saved_ranks();
        core::Archive ar(states.front());
        run_state(ar, scene_hash, sim, decomposition.get(), protocol, counters, saved);
        writer_holder = std::make_unique<H5mdWriter>(info, comm, ar);
        if (!ar.at_end())
          throw RuntimeError("checkpoint of step " + std::to_string(resumed_step) +
                             ": its state is longer than this talus reads (another version?)");
        if (saved != size) merge_states(states, scene_hash, sim, decomposition.get(), rank);
        std::ostringstream os;
        os << "resumed from the checkpoint of step " << resumed_step << " (t = " << sim.time()
           << " s) in " << checkpoints.folder();
        if (saved != size)
          os << ", written on " << saved << (saved > 1 ? " ranks" : " rank")
             << " and taken over by " << size << ": the run continues, not bit-identically";
        log::info(os.str());
      } else {
        log::info("no checkpoint in " + checkpoints.folder() + ": starting from step 0");
      }
    }
    if (!writer_holder) {
      writer_holder = std::make_unique<H5mdWriter>(info, comm);
      if (protocol) writer_holder->declare_extra_observables(protocol->name(), protocol->columns());
      writer_holder->write_static(sim.disks());
      writer_holder->write_frame(0, 0.0, sim.disks(), disk_fields(), &sim.removed_disks());
    }
    H5mdWriter& writer = *writer_holder;

    {
      std::ostringstream os;
      const long long n_disks = parallel::sum(static_cast<long long>(sim.disks().n_local()), comm);
      os << (options.prepare ? "preparing " : "running ") << options.scene_path << ": " << n_disks
         << " disks on " << size << (size > 1 ? " ranks, " : " rank, ") << sim.walls().size()
         << " walls, ";
      if (protocol)
        os << "protocol '" << protocol->name() << "' (steps of " << sim.step_settings().dt << " s";
      else
        os << plan.n_steps << " steps of " << sim.step_settings().dt << " s";
      if (protocol && plan.n_steps != std::numeric_limits<std::int64_t>::max())
        os << ", at most " << plan.n_steps;
      os << (protocol ? ")" : "") << ", kernel '" << sim.kernel_name() << "', output "
         << out_file.string();
      log::info(os.str());
    }

    const auto& out = plan.output;
    const std::int64_t frame_every = out.frame_every;
    const std::int64_t contacts_every = contact_snapshot_every(out);
    Stopwatch clock;
    double last_progress = 0, last_checkpoint = 0;
    const double checkpoint_seconds = 60.0 * options.checkpoint_minutes;
    const std::int64_t first_step = sim.step_index();
    bool protocol_done = false, stopped = false;
    int stopped_by = 0;  // the signal that stopped the run
    // Collective: every rank takes the checkpoint of step k (the state after its output).
    auto take_checkpoint = [&](std::int64_t k, const char* why) {
      Stopwatch ck;
      core::Archive ar;
      RunCounters now = counters;
      now.wall_seconds += clock.seconds();
      run_state(ar, scene_hash, sim, decomposition.get(), protocol, now);
      writer.checkpoint(ar);
      const std::string dir = checkpoints.write(k, ar.bytes(), writer.temporary_path());
      last_checkpoint = clock.seconds();
      std::ostringstream os;
      os << "checkpoint of step " << k << " (" << why << ") in " << dir << ", "
         << format_seconds(ck.seconds());
      log::info(os.str());
    };
    // Test hook: TALUS_TEST_FAIL_RANK=r [TALUS_TEST_FAIL_STEP=k] makes rank r throw at step
    // k (default 1), to prove that a failure on one rank ends the whole job.
    int fail_rank = -1;
    std::int64_t fail_step = 1;
    if (const char* e = std::getenv("TALUS_TEST_FAIL_RANK")) fail_rank = std::atoi(e);
    if (const char* e = std::getenv("TALUS_TEST_FAIL_STEP")) fail_step = std::atoll(e);
    for (std::int64_t s = first_step; s < plan.n_steps; ++s) {
      if (rank == fail_rank && s + 1 == fail_step)
        throw RuntimeError("injected failure on rank " + std::to_string(rank) +
                           " (TALUS_TEST_FAIL_RANK)");
      if (plan.create_bonds && sim.step_index() == plan.bond_step) {
        const std::int64_t n = sim.create_bonds();
        log::info("created " + std::to_string(n) + " cement bonds at step " + std::to_string(s));
      }
      if (protocol) protocol->before_step(sim);
      const solver::StepReport& rep = sim.step();  // starts the force windows (set above)
      counters.total_sweeps += rep.solve.sweeps;
      if (protocol) protocol_done = protocol->after_step(sim);
      const bool last = s + 1 == plan.n_steps || protocol_done;
      const std::int64_t k = sim.step_index();
      if (out.observables_every > 0 && (k % out.observables_every == 0 || last))
        writer.append_observables(rep, sim.walls(),
                                  protocol ? protocol->values() : std::vector<double>{},
                                  counters.wall_seconds + clock.seconds());
      if ((frame_every > 0 && k % frame_every == 0) || last)
        writer.write_frame(k, sim.time(), sim.disks(), disk_fields(), &sim.removed_disks());
      if ((contacts_every > 0 && k % contacts_every == 0) || last)
        writer.write_contacts(k, sim.time(), sim.contacts(), sim.disks(),
                              window_steps > 1 ? sim.force_window_steps() : 0);
      const double elapsed = clock.seconds();
      if (elapsed - last_progress >= out.progress_seconds || last) {
        last_progress = elapsed;
        double eta = elapsed / static_cast<double>(s + 1 - first_step) *
                     static_cast<double>(plan.n_steps - s - 1);
        std::ostringstream os;
        if (protocol) {
          const double f = protocol->fraction_done();
          eta = f > 0 ? elapsed * (1 - f) / f : -1;  // "?" while unknown
          os << "step " << k << "  " << protocol->progress() << "  t " << std::setprecision(4)
             << sim.time();
        } else {
          os << "step " << k << "/" << plan.n_steps << "  t " << std::setprecision(4) << sim.time();
        }
        os << " s  contacts " << rep.n_contacts << "  sweeps " << rep.solve.sweeps << "  residual "
           << std::scientific << std::setprecision(2) << rep.solve.residual << std::defaultfloat;
        if (rep.solve.not_converged_steps > 0)
          os << "  non-converged " << rep.solve.not_converged_steps;
        if (rep.solve.guard_extended_steps > 0)
          os << "  guard-extended " << rep.solve.guard_extended_steps;
        os << "  elapsed " << format_seconds(elapsed) << "  left " << format_seconds(eta);
        log::info(os.str());
      }
      // A signal may reach one rank only (mpirun, a scheduler): every rank stops, or
      // checkpoints, together; so does a checkpoint that one rank's clock says is due. In a
      // parallel run the ranks agree on these every kPollSteps steps (a collective per step
      // costs more than the step's own reductions at scale), at a checkpoint step and at the
      // last; a signal is acted on within kPollSteps steps.
      const bool step_due = options.checkpoint_steps > 0 && k % options.checkpoint_steps == 0;
      const bool due =
          !last &&
          (step_due || (checkpoint_seconds > 0 && elapsed - last_checkpoint >= checkpoint_seconds));
      int flags[3] = {g_stop_signal.load(), g_checkpoint_signal.load(), due ? 1 : 0};
      if (size > 1) {
        if (k % kPollSteps == 0 || step_due || last)
          parallel::max_in_place(flags, 3, comm);
        else
          flags[0] = flags[1] = flags[2] = 0;  // this rank's flags wait for the next poll
      }
      const int stop_signal = flags[0];
      // (Before a stop's extra frame below: the continued run must not hold it.)
      if (!last && (flags[0] != 0 || flags[1] != 0 || flags[2] != 0))
        take_checkpoint(k, flags[0] == SIGTERM ? "SIGTERM"
                           : flags[0] != 0     ? "SIGINT"
                           : flags[1] != 0     ? "SIGUSR1"
                                               : "periodic");
      if (flags[1] != 0) g_checkpoint_signal.store(0);
      if (stop_signal != 0) {
        log::warning("signal " + std::to_string(stop_signal) + " received: stopping after step " +
                     std::to_string(k) +
                     "; the output file holds the run up to this step, and `talus run ... "
                     "--restart` continues it from the checkpoint");
        if (!((frame_every > 0 && k % frame_every == 0) || last))
          writer.write_frame(k, sim.time(), sim.disks(), disk_fields(), &sim.removed_disks());
        stopped = true;
        stopped_by = stop_signal;
        break;
      }
      if (protocol_done) break;
    }
    if (protocol && !protocol_done && options.prepare && !stopped)
      throw RuntimeError("the preparation ended before the sample was static");
    if (protocol) protocol->finish(sim, writer);
    // How the run ended, in the file (docs/output.md: talus_completed, talus_stop_reason).
    std::string stop_reason = "completed";
    if (stopped)
      stop_reason = "signal " + std::to_string(stopped_by);
    else if (protocol && protocol_done && !protocol->failure().empty())
      stop_reason = "failed: " + protocol->failure();
    writer.close(stop_reason);
    if (protocol) {
      protocols::RunFiles files;
      files.output_dir = out_file.has_parent_path() ? out_file.parent_path().string() : ".";
      files.output_stem = out_file.stem().string();
      files.scene_file = options.scene_path;
      files.command_line = options.command_line;
      files.overwrite = options.overwrite || resumed_step >= 0;
      std::string error = rank == 0 ? write_summary(*protocol, files) : std::string();
      if (error.empty()) error = protocol->write_files(files, rank);
      parallel::broadcast(error, comm);
      if (!error.empty()) {
        log::error(error);
        return 1;
      }
      if (protocol_done && !protocol->failure().empty()) {
        checkpoints.remove_all();  // a rerun would end the same way
        log::error(protocol->failure() + "; wrote " + out_file.string() +
                   " (the run up to that step)");
        return 1;
      }
      if (options.prepare && protocol_done)
        log::info("wrote the prepared file " + protocols::preparation_product(spec));
    }
    if (stopped) return 1;
    checkpoints.remove_all();  // the run is complete: nothing to resume
    std::ostringstream os;
    os << "done: " << sim.step_index() << " steps, " << counters.total_sweeps << " sweeps, "
       << sim.last_report().solve.not_converged_steps << " non-converged step(s), "
       << sim.last_report().solve.guard_extended_steps
       << " step(s) extended by the residual guard, " << format_seconds(clock.seconds())
       << "; wrote " << out_file.string();
    log::info(os.str());
    for (long long k : options.save_problem_steps)
      if (k > sim.step_index()) {
        std::ostringstream w;
        w << "--save-problem: the run ended at step " << sim.step_index() << ", before step " << k
          << "; that problem was not saved";
        log::warning(w.str());
      }
    return 0;
  } catch (const InputError& e) {
    report_input_error(e);
    if (size > 1) {
      std::error_code ec;
      fs::remove(out_file.string() + ".tmp", ec);
      lock.release();
      parallel::Environment::abort(2);
    }
    return 2;
  } catch (const std::exception& e) {
    log::error(std::string("run failed at step ") + std::to_string(sim.step_index()) + ": " +
               e.what());
    log::error("no output file was written (an existing one is untouched)");
    // A restart that failed before its writer took over the checkpoint's copy of the output.
    if (!writer_holder && size == 1) {
      std::error_code ec;
      fs::remove(out_file.string() + ".tmp", ec);
    }
    // The output closed and removed now, before MPI ends (a full disk: docs/output.md). When
    // HDF5 could not close it, MPI_Finalize would crash in HDF5's clean-up: abort instead.
    if (writer_holder && size == 1 && !writer_holder->discard()) {
      log::error(
          "the output could not be closed (is the disk full?): ending without MPI's "
          "clean-up");
      lock.release();
      parallel::Environment::abort(1);
    }
    // Other ranks may be inside a collective call: end the whole job now rather than hang,
    // removing the partial file first (the writer's own clean-up would be collective).
    if (size > 1) {
      std::error_code ec;
      fs::remove(out_file.string() + ".tmp", ec);
      lock.release();
      parallel::Environment::abort(1);
    }
    return 1;
  }
}

}  // namespace talus::app
