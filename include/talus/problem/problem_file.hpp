// HDF5 files of saved contact problems and of their solutions (format: docs/output.md,
// "Saved contact problems"). Both are written to PATH.tmp and renamed when complete.
#pragma once

#include <string>

#include "talus/problem/contact_problem.hpp"

namespace talus::problem {

void write_problem(const std::string& path, const ContactProblem& p);
/// Reads and validates a problem; InputError naming the file and what is wrong.
ContactProblem read_problem(const std::string& path);

/// Writes a solution of `p` (sizes must match).
void write_solution(const std::string& path, const ContactProblem& p, const Solution& s);
/// Reads a solution and checks it fits `p` (same contact and body counts).
Solution read_solution(const std::string& path, const ContactProblem& p);

}  // namespace talus::problem
