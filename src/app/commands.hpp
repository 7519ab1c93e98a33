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

}  // namespace talus::app
