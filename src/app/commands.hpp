// The talus executable's command line: one CLI11 application (cli.cpp) to which every
// sub-command adds its options. main() parses the command line before MPI starts, so that
// --help, --version and a bad command line end without it; the parsed sub-command leaves a
// Command behind, which main() runs, with MPI when it needs it.
#pragma once

#include "talus/parallel/environment.hpp"

#include <CLI/CLI.hpp>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

namespace talus::app {

/// What a parsed sub-command does.
struct Command {
  /// Runs it; returns the exit status (0 ok, 2 bad input, 1 run-time failure). Collective over
  /// `comm` when `needs_mpi`; otherwise MPI is not started and `comm` is parallel::no_comm().
  std::function<int(parallel::Comm comm)> run;
  bool needs_mpi = true;
  /// run, prepare: the signal handlers (run_driver.hpp) go in before MPI starts.
  bool handles_signals = false;
};

/// The `talus` application with every sub-command; parsing it sets `chosen` to the sub-command
/// given. `command_line` is the whole command line, for the run files.
void build_cli(CLI::App& talus, Command& chosen, const std::string& command_line);

/// `talus solve PROBLEM.h5 ...` (solve_command.cpp): solves a saved contact problem, tracing
/// error against time. Its Command is collective.
void add_solve_command(CLI::App& talus, Command& chosen);

/// `talus analyse RUN.h5 [-o OUT.h5] [--frames ...] [--overwrite]` (analyse_command.cpp): the
/// microstructure analysis of a run file. Serial: on rank 0 (the other ranks of an MPI job
/// return 0 at once).
void add_analyse_command(CLI::App& talus, Command& chosen);

// ---- helpers for the sub-commands' options --------------------------------------------------

/// A check of an option's value by `ok`; a value it refuses is bad input, reported as
/// "--option: needs <what>, not '<value>'".
CLI::Validator needs(const std::string& what, std::function<bool(const std::string&)> ok);
/// A finite number for which `ok` holds (e.g. "a number > 0").
CLI::Validator number(const std::string& what, std::function<bool(double)> ok);
/// A number for which `ok` holds, given to the option as an integer (truncated: 1e5 is 100000).
CLI::Validator integer(const std::string& what, std::function<bool(double)> ok);
/// One of `words`: shown as the option's type ("nlgs|tao") and offered by the completion.
CLI::Option* choices(CLI::Option* option, const std::vector<std::string>& words);
/// `-q, --quiet`: warnings and errors only.
void add_quiet_flag(CLI::App& command);

/// The rank this process will have in its MPI job, from the launcher's environment (Open MPI,
/// MPICH, PMIx, SLURM); 0 outside a job. Lets a command that does not start MPI print once.
int launcher_rank();

/// Logs a command-line error and the hint to run `talus [COMMAND] --help`; returns 2 (bad
/// input).
int usage_error(const std::string& message, const std::string& command = "");

/// The manual page (roff, man(7)) of `talus`, from its definitions: every sub-command with its
/// positionals and options, their types and defaults (`talus man`; docs/talus.1).
void write_man_page(CLI::App& talus, std::ostream& out);
/// A bash completion script of `talus` from the same definitions: sub-commands, their
/// options, the words of a choice, files of the positionals' kind (`talus completion bash`).
void write_bash_completion(CLI::App& talus, std::ostream& out);

}  // namespace talus::app
