// Sub-commands of the talus executable that live outside main.cpp.
#pragma once

#include <mpi.h>

#include <string>
#include <vector>

namespace talus::app {

/// `talus solve PROBLEM.h5 ...`: solves a saved contact problem, tracing error against time.
/// Collective over comm. Returns the exit status.
int solve_command(const std::vector<std::string>& args, MPI_Comm comm);

extern const char* kSolveHelp;

/// `talus analyse RUN.h5 [-o OUT.h5] [--frames ...] [--overwrite]` (app/analyse_command.cpp):
/// the microstructure analysis of a run file. Serial: on rank 0 (the other ranks of an MPI job
/// return 0 at once). Returns the exit status.
int analyse_command(const std::vector<std::string>& args, int rank);

/// Logs a command-line error and the hint to run `talus --help`; returns 2 (bad input).
int usage_error(const std::string& message);

}  // namespace talus::app
