// talus: contact dynamics (NSCD, Moreau-Jean) of cohesive granular geomaterials.
//   talus run SCENE.toml [--set key=value ...] [-o OUTDIR] [--overwrite]
//   talus prepare SCENE.toml [--set key=value ...] [--overwrite]
//   talus check SCENE.toml [--set key=value ...]
//   talus analyse RUN.h5 [-o OUT.h5] [--frames last|all|K[,K...]] [--overwrite]
//   talus solve PROBLEM.h5 [--method ...] (see app/solve_command.cpp)
//   talus --help | --version
// Exit status: 0 success, 2 bad input, 1 run-time failure.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "talus/app/run_driver.hpp"
#include "talus/core/build_info.hpp"
#include "talus/core/log.hpp"
#include "talus/parallel/environment.hpp"

namespace {

const char* kHelp =
    "talus - contact dynamics (NSCD, Moreau-Jean) of cohesive granular geomaterials\n"
    "\n"
    "usage:\n"
    "  talus run SCENE.toml [--set key=value ...] [-o OUTDIR] [--overwrite]\n"
    "            [--save-problem STEP[,STEP...]] [--restart] [--checkpoint-minutes M]\n"
    "            [--checkpoint-steps K]\n"
    "      run a scene; writes OUTDIR/<output.file> (HDF5, H5MD layout) and an .xdmf\n"
    "      companion for ParaView. OUTDIR defaults to out/<scene name>. A test scene\n"
    "      ([biaxial]) also writes OUTDIR/<name>.summary.json.\n"
    "  talus prepare SCENE.toml [--set key=value ...] [--overwrite] [--restart] [...]\n"
    "      make the prepared sample of the scene's [sample] section (deposition,\n"
    "      relaxation, membranes) and write it to sample.file, with the relaxation run\n"
    "      next to it (<sample>.relax.h5)\n"
    "  talus check SCENE.toml [--set key=value ...]\n"
    "      validate a scene (every problem listed with file, line and key); runs nothing\n"
    "  talus analyse RUN.h5 [-o OUT.h5] [--frames last|all|K[,K...]] [--overwrite]\n"
    "      microstructure analysis of a run's contact snapshots (stress, populations,\n"
    "      skeleton, force PDFs, fabric, profiles); writes OUT.h5, by default\n"
    "      <RUN stem>.analysis.h5 next to RUN.h5. Serial: under mpiexec, rank 0 works\n";
const char* kHelpRest =
    "  talus --help       this text\n"
    "  talus --version    version and git hash\n"
    "\n"
    "options:\n"
    "  --set key=value    override a scene key, value in TOML syntax, e.g.\n"
    "                     --set solver.dt=5e-5 --set 'output.file=\"a.h5\"' --set "
    "laws.0.friction=0.4\n"
    "  -o, --output DIR   output folder (analyse: output file)\n"
    "  --overwrite        replace an existing output file (default: refuse)\n"
    "  --frames SEL       analyse: last (default), all, or a comma list of contact\n"
    "                     snapshot indices (the NNNNNN of contacts/frames/NNNNNN)\n"
    "  --save-problem K   run: save the contact problem of step K (or a comma list)\n"
    "                     to OUTDIR/<output stem>.problemK.h5 for `talus solve`\n"
    "  --restart          run, prepare: continue from the newest valid checkpoint in\n"
    "                     OUTDIR/<output stem>.checkpoint (start afresh when there is\n"
    "                     none); same scene and --set options; another rank count\n"
    "                     continues the run, not bit-identically\n"
    "  --checkpoint-minutes M  run, prepare: a checkpoint every M minutes of wall time\n"
    "                     (default 30; 0: only on SIGUSR1, SIGTERM, SIGINT); the last\n"
    "                     two are kept, all are removed when the run completes\n"
    "  --checkpoint-steps K    run, prepare: also one every K steps (default 0: none)\n"
    "  -q, --quiet        warnings and errors only\n"
    "\n"
    "exit status: 0 success, 2 bad input, 1 run-time failure\n"
    "documentation: docs/input.md (scene keys), docs/output.md (file layout)\n";

}  // namespace

namespace talus::app {

int usage_error(const std::string& message) {
  log::error(message);
  std::fprintf(stderr, "run 'talus --help' for usage\n");
  return 2;
}

}  // namespace talus::app

using talus::app::usage_error;

int main(int argc, char** argv) {
  // run and prepare: handlers before MPI starts, so that a scheduler's early SIGTERM is kept
  // for the first step's checkpoint (the other commands keep the default: a signal ends them).
  if (argc > 1 && (std::strcmp(argv[1], "run") == 0 || std::strcmp(argv[1], "prepare") == 0))
    talus::app::install_signal_handlers();
  talus::parallel::Environment env(&argc, &argv);
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string command_line;
  for (int k = 0; k < argc; ++k) {
    if (k) command_line += ' ';
    command_line += argv[k];
  }

  if (args.empty()) return usage_error("no command given");
  if (args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    if (env.rank() == 0) {
      std::fputs(kHelp, stdout);
      std::fputs(talus::app::kSolveHelp, stdout);
      std::fputs(kHelpRest, stdout);
    }
    return 0;
  }
  if (args[0] == "--version") {
    if (env.rank() == 0)
      std::printf("talus %s (git %s, %s, %s, PETSc %s)\n", talus::version(), talus::git_hash(),
                  talus::build_type(), talus::compiler(), talus::have_petsc() ? "on" : "off");
    return 0;
  }
  const std::string command = args[0];
  if (command == "analyse" || command == "analyze")
    return talus::app::analyse_command(args, env.rank());
  if (command == "solve") return talus::app::solve_command(args, env.comm());
  if (command != "run" && command != "check" && command != "prepare")
    return usage_error("unknown command '" + command + "'");

  talus::app::RunOptions options;
  options.command_line = command_line;
  options.prepare = command == "prepare";
  for (std::size_t k = 1; k < args.size(); ++k) {
    const std::string& a = args[k];
    auto value = [&](const char* name) -> const std::string* {
      if (k + 1 >= args.size()) return nullptr;
      (void)name;
      return &args[++k];
    };
    if (a == "--set") {
      const std::string* v = value("--set");
      if (!v) return usage_error("--set needs key=value");
      options.overrides.push_back(*v);
    } else if (a.rfind("--set=", 0) == 0) {
      options.overrides.push_back(a.substr(6));
    } else if (a == "-o" || a == "--output") {
      const std::string* v = value("-o");
      if (!v) return usage_error(a + " needs a folder");
      options.output_dir = *v;
    } else if (a == "--overwrite") {
      options.overwrite = true;
    } else if (a == "--save-problem" && command == "run") {
      const std::string* v = value("--save-problem");
      if (!v) return usage_error("--save-problem needs STEP[,STEP...]");
      std::stringstream list(*v);
      std::string item;
      while (std::getline(list, item, ',')) {
        char* end = nullptr;
        const long long step = std::strtoll(item.c_str(), &end, 10);
        if (item.empty() || *end != '\0' || step < 1)
          return usage_error("--save-problem: '" + item + "' is not a step number >= 1");
        options.save_problem_steps.push_back(step);
      }
    } else if (a == "--restart" && command != "check") {
      options.restart = true;
    } else if ((a == "--checkpoint-minutes" || a == "--checkpoint-steps") && command != "check") {
      const std::string* v = value(a.c_str());
      char* end = nullptr;
      const double x = v ? std::strtod(v->c_str(), &end) : -1;
      if (!v || v->empty() || *end != '\0' || !(x >= 0) || !std::isfinite(x) ||
          (a == "--checkpoint-steps" && x != std::floor(x)))
        return usage_error(a + " needs a number >= 0" +
                           (a == "--checkpoint-steps" ? std::string(" (whole)") : std::string()));
      if (a == "--checkpoint-minutes")
        options.checkpoint_minutes = x;
      else
        options.checkpoint_steps = static_cast<long long>(x);
    } else if (a == "-q" || a == "--quiet") {
      talus::log::set_level(talus::log::Level::warning);
    } else if (!a.empty() && a[0] == '-') {
      return usage_error("unknown option '" + a + "'");
    } else if (options.scene_path.empty()) {
      options.scene_path = a;
    } else {
      return usage_error("more than one scene file given ('" + options.scene_path + "', '" + a +
                         "')");
    }
  }
  if (options.scene_path.empty()) return usage_error(command + " needs a scene file");
  try {
    if (command == "check") return talus::app::check_scene(options, env.comm());
    return talus::app::run_scene(options, env.comm());
  } catch (const std::exception& e) {
    talus::log::error(e.what());
    return 1;
  }
}
