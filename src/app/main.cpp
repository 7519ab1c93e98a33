// talus: contact dynamics (NSCD, Moreau-Jean) of cohesive granular geomaterials.
//   talus run SCENE.toml [--set key=value ...] [-o OUTDIR] [--overwrite] [--restart] ...
//   talus prepare SCENE.toml [--set key=value ...] [--overwrite] [--restart] ...
//   talus check SCENE.toml [--set key=value ...]
//   talus analyse RUN.h5 [-o OUT.h5] [--frames last|all|K[,K...]] [--overwrite]
//   talus solve PROBLEM.h5 [--method ...]
//   talus man | completion bash | help [COMMAND] | --help | --version
// The options are defined once, in app/cli.cpp and the commands' files (CLI11); `talus
// COMMAND --help` lists them. Exit status: 0 success, 2 bad input, 1 run-time failure.
#include <cstdio>
#include <string>

#include "commands.hpp"
#include "talus/app/run_driver.hpp"
#include "talus/parallel/environment.hpp"

int main(int argc, char** argv) {
  std::string command_line;
  for (int k = 0; k < argc; ++k) {
    if (k) command_line += ' ';
    command_line += argv[k];
  }
  // The command line is parsed before MPI starts (launchers pass the arguments on unchanged):
  // --help, --version, the manual page and a bad command line end without MPI_Init.
  talus::app::Command command;
  CLI::App talus_cli;
  talus::app::build_cli(talus_cli, command, command_line);
  std::string given;  // the sub-command named on the command line, for the usage hint
  try {
    talus_cli.parse(argc, argv);
  } catch (const CLI::CallForVersion& e) {
    if (talus::app::launcher_rank() == 0) std::printf("%s\n", e.what());
    return 0;
  } catch (const CLI::Success& e) {  // --help
    return talus::app::launcher_rank() == 0 ? talus_cli.exit(e) : 0;
  } catch (const CLI::ParseError& e) {
    const auto parsed = talus_cli.get_subcommands();
    if (!parsed.empty()) given = parsed.front()->get_name();
    return talus::app::usage_error(e.what(), given);
  }
  if (!command.run) return talus::app::usage_error("no command given");
  if (!command.needs_mpi) return command.run(talus::parallel::no_comm());
  // run and prepare: handlers before MPI starts, so that a scheduler's early SIGTERM is kept
  // for the first step's checkpoint (the other commands keep the default: a signal ends them).
  if (command.handles_signals) talus::app::install_signal_handlers();
  talus::parallel::Environment env(&argc, &argv);
  return command.run(env.comm());
}
