// The `talus run` loop: builds the scene, steps it, writes the output and progress lines.
#pragma once

#include "talus/parallel/environment.hpp"

#include <string>
#include <vector>

namespace talus::app {

struct RunOptions {
  std::string scene_path;
  std::vector<std::string> overrides;  ///< --set key=value
  std::string output_dir;              ///< -o; default "out/<scene stem>"
  bool overwrite = false;              ///< replace an existing output file
  bool prepare = false;                ///< `talus prepare`: make the scene's [sample]
  /// --save-problem STEP[,STEP...]: write the contact problem of these steps (serial runs)
  /// to OUTDIR/<output stem>.problem<STEP>.h5 (see problem/problem_file.hpp).
  std::vector<long long> save_problem_steps;
  /// --restart: continue from the newest valid checkpoint next to the output file (its
  /// <stem>.checkpoint folder); start from step 0 when there is none.
  bool restart = false;
  /// --checkpoint-minutes M: a checkpoint every M minutes of wall time (0: none but on
  /// SIGUSR1, SIGTERM and SIGINT).
  double checkpoint_minutes = 30;
  /// --checkpoint-steps K: also a checkpoint every K steps (0: none).
  long long checkpoint_steps = 0;
  std::string command_line;
};

/// Runs a scene; returns the process exit status (0 ok, 1 run-time failure, 2 bad input).
/// Collective over `comm`. Messages go to the log.
/// SIGTERM, SIGINT: stop after the current step with a checkpoint and the output so far (a
/// second one ends the process at once); SIGUSR1: a checkpoint, and go on. A signal that comes
/// before the first step (while MPI starts, the scene is read, a checkpoint is restored) is
/// kept for the first step's end. main() installs them first of all, for run and prepare.
void install_signal_handlers();

int run_scene(const RunOptions& options, parallel::Comm comm);
/// Validates a scene (reads it, builds it) without running or writing anything.
int check_scene(const RunOptions& options, parallel::Comm comm);

}  // namespace talus::app
