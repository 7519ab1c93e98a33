// Point-to-point exchange of variable-size buffers with a set of neighbour ranks (halo
// exchange of ghosts, interface velocities, migrating disks).
#pragma once

#include <mpi.h>

#include <cstdint>
#include <vector>

namespace talus::parallel {

/// Exchanges variable-size buffers of doubles with a set of neighbour ranks (non-blocking
/// sends and receives of the counts, then of the data). Collective over the neighbours:
/// if rank a lists b, b must list a. Returns the buffers received, one per neighbour, in
/// the order of `neighbours`. `send[k]` goes to `neighbours[k]`.
///
/// The counts travel with tag 2 tag and the data with tag 2 tag + 1, so two exchanges with
/// different `tag`s never match each other's messages. A neighbour listed twice gets (and
/// must send) two messages, matched in list order (MPI's non-overtaking rule).
/// Throws RuntimeError, before any communication, when a neighbour is this rank itself, is
/// out of range, when send.size() != neighbours.size(), or when the tag is out of range.
std::vector<std::vector<double>> exchange(const std::vector<int>& neighbours,
                                          const std::vector<std::vector<double>>& send,
                                          MPI_Comm comm, int tag = 0);
/// Same for int64 buffers.
std::vector<std::vector<std::int64_t>> exchange(const std::vector<int>& neighbours,
                                                const std::vector<std::vector<std::int64_t>>& send,
                                                MPI_Comm comm, int tag = 0);

}  // namespace talus::parallel
