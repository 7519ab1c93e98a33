/* MPI traffic counter (issue 19, item 1: a communication model from measured messages and
 * bytes, not assumed ones). A PMPI interposition library: preload it into any MPI program
 * and every rank writes, at MPI_Finalize, how many calls of each MPI function it made, how
 * many bytes they carried and how long it spent in them.
 *
 *     TALUS_MPI_TRAFFIC=out/traffic LD_PRELOAD=build/release/libtalus_mpi_traffic.so \
 *         mpiexec -n 2 build/release/talus run input/shear.toml ...
 *     -> out/traffic.rank0.json, out/traffic.rank1.json
 *
 * (with mpiexec, pass the variables with -x NAME or export them: Open MPI forwards the
 * environment of the launching shell). Without TALUS_MPI_TRAFFIC it writes nothing (the
 * wrappers still count: two clock reads per call).
 *
 * Bytes are the payload a rank sends: count x type size for point-to-point sends, the input
 * vector of a reduction or gather, the root's buffer of a broadcast. Receives are counted as
 * calls and bytes received (their count argument is an upper bound; the status gives the
 * size when the caller asks for it, so received bytes are the posted counts). Seconds are wall
 * time inside the call (a wait's time is where the latency of non-blocking calls shows up).
 * Sends are also counted per destination ("peers"), which gives the neighbour count. Only the
 * functions below are wrapped; the others run unseen (MPI-IO is not counted).
 * tools/comm_model.py runs the scenes with it and builds the model.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <execinfo.h>
#include <mpi.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum {
  kAllreduce, kIallreduce, kReduce, kBcast, kAllgather, kAllgatherv, kGather, kGatherv,
  kScatter, kScatterv, kAlltoall, kAlltoallv, kBarrier, kScan, kExscan, kIsend, kIrecv,
  kSend, kRecv, kSendrecv, kWait, kWaitall, kWaitany, kWaitsome, kTest, kTestall, kProbe,
  kIprobe, kCount
};
static const char* const kNames[kCount] = {
    "MPI_Allreduce", "MPI_Iallreduce", "MPI_Reduce", "MPI_Bcast", "MPI_Allgather",
    "MPI_Allgatherv", "MPI_Gather", "MPI_Gatherv", "MPI_Scatter", "MPI_Scatterv",
    "MPI_Alltoall", "MPI_Alltoallv", "MPI_Barrier", "MPI_Scan", "MPI_Exscan", "MPI_Isend",
    "MPI_Irecv", "MPI_Send", "MPI_Recv", "MPI_Sendrecv", "MPI_Wait", "MPI_Waitall",
    "MPI_Waitany", "MPI_Waitsome", "MPI_Test", "MPI_Testall", "MPI_Probe", "MPI_Iprobe"};

static long long calls[kCount];
static long long bytes[kCount];
static double seconds[kCount];
/* Point-to-point sends per destination rank (of the communicator of the send; talus sends on
 * duplicates of MPI_COMM_WORLD, whose ranks are the world's). */
enum { kMaxPeers = 65536 };
static long long peer_calls[kMaxPeers];
static long long peer_bytes[kMaxPeers];

/* With TALUS_MPI_TRAFFIC_SITES=1, collective calls are also counted per call site: the
 * first kSiteDepth return addresses, written as object+offset (addr2line -e OBJECT OFFSET
 * names them; tools/comm_model.py sites does). */
enum { kSiteDepth = 6, kMaxSites = 4096 };
struct Site {
  void* pc[kSiteDepth];
  int depth;
  int function;
  long long calls;
};
static struct Site sites[kMaxSites];
static int n_sites = -1; /* -1: not yet decided whether to record */

static void count_site(int function) {
  if (n_sites < 0) {
    const char* on = getenv("TALUS_MPI_TRAFFIC_SITES");
    n_sites = (on && *on && *on != '0') ? 0 : -2;
  }
  if (n_sites == -2) return;
  void* pc[kSiteDepth + 2];
  int depth = backtrace(pc, kSiteDepth + 2) - 2; /* leave out count_site and the wrapper */
  if (depth < 0) depth = 0;
  for (int k = 0; k < n_sites; ++k) {
    if (sites[k].function != function || sites[k].depth != depth) continue;
    if (memcmp(sites[k].pc, pc + 2, (size_t)depth * sizeof(void*)) == 0) {
      sites[k].calls += 1;
      return;
    }
  }
  if (n_sites == kMaxSites) return;
  struct Site* st = &sites[n_sites++];
  memcpy(st->pc, pc + 2, (size_t)depth * sizeof(void*));
  st->depth = depth;
  st->function = function;
  st->calls = 1;
}

static void count_peer(int dest, long long b) {
  if (dest < 0 || dest >= kMaxPeers) return;
  peer_calls[dest] += 1;
  peer_bytes[dest] += b;
}

static long long type_bytes(int count, MPI_Datatype type) {
  int size = 0;
  if (count <= 0 || type == MPI_DATATYPE_NULL) return 0;
  PMPI_Type_size(type, &size);
  return (long long)count * size;
}

#define ENTER double t0_ = PMPI_Wtime()
#define LEAVE(k, b)                        \
  do {                                     \
    seconds[k] += PMPI_Wtime() - t0_;      \
    calls[k] += 1;                         \
    bytes[k] += (b);                       \
  } while (0)

int MPI_Allreduce(const void* s, void* r, int n, MPI_Datatype t, MPI_Op op, MPI_Comm c) {
  ENTER;
  int e = PMPI_Allreduce(s, r, n, t, op, c);
  LEAVE(kAllreduce, type_bytes(n, t));
  count_site(kAllreduce);
  return e;
}
int MPI_Iallreduce(const void* s, void* r, int n, MPI_Datatype t, MPI_Op op, MPI_Comm c,
                   MPI_Request* q) {
  ENTER;
  int e = PMPI_Iallreduce(s, r, n, t, op, c, q);
  LEAVE(kIallreduce, type_bytes(n, t));
  count_site(kIallreduce);
  return e;
}
int MPI_Reduce(const void* s, void* r, int n, MPI_Datatype t, MPI_Op op, int root, MPI_Comm c) {
  ENTER;
  int e = PMPI_Reduce(s, r, n, t, op, root, c);
  LEAVE(kReduce, type_bytes(n, t));
  count_site(kReduce);
  return e;
}
int MPI_Bcast(void* b, int n, MPI_Datatype t, int root, MPI_Comm c) {
  ENTER;
  int e = PMPI_Bcast(b, n, t, root, c);
  int me = 0;
  PMPI_Comm_rank(c, &me);
  LEAVE(kBcast, me == root ? type_bytes(n, t) : 0);
  count_site(kBcast);
  return e;
}
int MPI_Allgather(const void* s, int sn, MPI_Datatype st, void* r, int rn, MPI_Datatype rt,
                  MPI_Comm c) {
  ENTER;
  int e = PMPI_Allgather(s, sn, st, r, rn, rt, c);
  LEAVE(kAllgather, type_bytes(sn, st));
  count_site(kAllgather);
  return e;
}
int MPI_Allgatherv(const void* s, int sn, MPI_Datatype st, void* r, const int* rn,
                   const int* displs, MPI_Datatype rt, MPI_Comm c) {
  ENTER;
  int e = PMPI_Allgatherv(s, sn, st, r, rn, displs, rt, c);
  LEAVE(kAllgatherv, type_bytes(sn, st));
  count_site(kAllgatherv);
  return e;
}
int MPI_Gather(const void* s, int sn, MPI_Datatype st, void* r, int rn, MPI_Datatype rt,
               int root, MPI_Comm c) {
  ENTER;
  int e = PMPI_Gather(s, sn, st, r, rn, rt, root, c);
  LEAVE(kGather, type_bytes(sn, st));
  count_site(kGather);
  return e;
}
int MPI_Gatherv(const void* s, int sn, MPI_Datatype st, void* r, const int* rn,
                const int* displs, MPI_Datatype rt, int root, MPI_Comm c) {
  ENTER;
  int e = PMPI_Gatherv(s, sn, st, r, rn, displs, rt, root, c);
  LEAVE(kGatherv, type_bytes(sn, st));
  count_site(kGatherv);
  return e;
}
int MPI_Scatter(const void* s, int sn, MPI_Datatype st, void* r, int rn, MPI_Datatype rt,
                int root, MPI_Comm c) {
  ENTER;
  int e = PMPI_Scatter(s, sn, st, r, rn, rt, root, c);
  LEAVE(kScatter, type_bytes(rn, rt));
  count_site(kScatter);
  return e;
}
int MPI_Scatterv(const void* s, const int* sn, const int* displs, MPI_Datatype st, void* r,
                 int rn, MPI_Datatype rt, int root, MPI_Comm c) {
  ENTER;
  int e = PMPI_Scatterv(s, sn, displs, st, r, rn, rt, root, c);
  LEAVE(kScatterv, type_bytes(rn, rt));
  count_site(kScatterv);
  return e;
}
int MPI_Alltoall(const void* s, int sn, MPI_Datatype st, void* r, int rn, MPI_Datatype rt,
                 MPI_Comm c) {
  ENTER;
  int e = PMPI_Alltoall(s, sn, st, r, rn, rt, c);
  int size = 1;
  PMPI_Comm_size(c, &size);
  LEAVE(kAlltoall, type_bytes(sn, st) * size);
  count_site(kAlltoall);
  return e;
}
int MPI_Alltoallv(const void* s, const int* sn, const int* sd, MPI_Datatype st, void* r,
                  const int* rn, const int* rd, MPI_Datatype rt, MPI_Comm c) {
  ENTER;
  int e = PMPI_Alltoallv(s, sn, sd, st, r, rn, rd, rt, c);
  int size = 1;
  long long b = 0;
  PMPI_Comm_size(c, &size);
  for (int i = 0; i < size; ++i) b += type_bytes(sn[i], st);
  LEAVE(kAlltoallv, b);
  count_site(kAlltoallv);
  return e;
}
int MPI_Barrier(MPI_Comm c) {
  ENTER;
  int e = PMPI_Barrier(c);
  LEAVE(kBarrier, 0);
  count_site(kBarrier);
  return e;
}
int MPI_Scan(const void* s, void* r, int n, MPI_Datatype t, MPI_Op op, MPI_Comm c) {
  ENTER;
  int e = PMPI_Scan(s, r, n, t, op, c);
  LEAVE(kScan, type_bytes(n, t));
  count_site(kScan);
  return e;
}
int MPI_Exscan(const void* s, void* r, int n, MPI_Datatype t, MPI_Op op, MPI_Comm c) {
  ENTER;
  int e = PMPI_Exscan(s, r, n, t, op, c);
  LEAVE(kExscan, type_bytes(n, t));
  count_site(kExscan);
  return e;
}
int MPI_Isend(const void* b, int n, MPI_Datatype t, int dest, int tag, MPI_Comm c,
              MPI_Request* q) {
  ENTER;
  int e = PMPI_Isend(b, n, t, dest, tag, c, q);
  LEAVE(kIsend, type_bytes(n, t));
  count_peer(dest, type_bytes(n, t));
  return e;
}
int MPI_Irecv(void* b, int n, MPI_Datatype t, int src, int tag, MPI_Comm c, MPI_Request* q) {
  ENTER;
  int e = PMPI_Irecv(b, n, t, src, tag, c, q);
  LEAVE(kIrecv, type_bytes(n, t));
  return e;
}
int MPI_Send(const void* b, int n, MPI_Datatype t, int dest, int tag, MPI_Comm c) {
  ENTER;
  int e = PMPI_Send(b, n, t, dest, tag, c);
  LEAVE(kSend, type_bytes(n, t));
  count_peer(dest, type_bytes(n, t));
  return e;
}
int MPI_Recv(void* b, int n, MPI_Datatype t, int src, int tag, MPI_Comm c, MPI_Status* st) {
  ENTER;
  int e = PMPI_Recv(b, n, t, src, tag, c, st);
  LEAVE(kRecv, type_bytes(n, t));
  return e;
}
int MPI_Sendrecv(const void* sb, int sn, MPI_Datatype st, int dest, int stag, void* rb, int rn,
                 MPI_Datatype rt, int src, int rtag, MPI_Comm c, MPI_Status* status) {
  ENTER;
  int e = PMPI_Sendrecv(sb, sn, st, dest, stag, rb, rn, rt, src, rtag, c, status);
  LEAVE(kSendrecv, type_bytes(sn, st));
  count_peer(dest, type_bytes(sn, st));
  return e;
}
int MPI_Wait(MPI_Request* q, MPI_Status* st) {
  ENTER;
  int e = PMPI_Wait(q, st);
  LEAVE(kWait, 0);
  return e;
}
int MPI_Waitall(int n, MPI_Request q[], MPI_Status st[]) {
  ENTER;
  int e = PMPI_Waitall(n, q, st);
  LEAVE(kWaitall, 0);
  return e;
}
int MPI_Waitany(int n, MPI_Request q[], int* index, MPI_Status* st) {
  ENTER;
  int e = PMPI_Waitany(n, q, index, st);
  LEAVE(kWaitany, 0);
  return e;
}
int MPI_Waitsome(int n, MPI_Request q[], int* out, int indices[], MPI_Status st[]) {
  ENTER;
  int e = PMPI_Waitsome(n, q, out, indices, st);
  LEAVE(kWaitsome, 0);
  return e;
}
int MPI_Test(MPI_Request* q, int* flag, MPI_Status* st) {
  ENTER;
  int e = PMPI_Test(q, flag, st);
  LEAVE(kTest, 0);
  return e;
}
int MPI_Testall(int n, MPI_Request q[], int* flag, MPI_Status st[]) {
  ENTER;
  int e = PMPI_Testall(n, q, flag, st);
  LEAVE(kTestall, 0);
  return e;
}
int MPI_Probe(int src, int tag, MPI_Comm c, MPI_Status* st) {
  ENTER;
  int e = PMPI_Probe(src, tag, c, st);
  LEAVE(kProbe, 0);
  return e;
}
int MPI_Iprobe(int src, int tag, MPI_Comm c, int* flag, MPI_Status* st) {
  ENTER;
  int e = PMPI_Iprobe(src, tag, c, flag, st);
  LEAVE(kIprobe, 0);
  return e;
}

int MPI_Finalize(void) {
  const char* prefix = getenv("TALUS_MPI_TRAFFIC");
  if (prefix && *prefix) {
    int rank = 0, size = 1;
    PMPI_Comm_rank(MPI_COMM_WORLD, &rank);
    PMPI_Comm_size(MPI_COMM_WORLD, &size);
    size_t len = strlen(prefix) + 32;
    char* path = malloc(len);
    snprintf(path, len, "%s.rank%d.json", prefix, rank);
    FILE* f = fopen(path, "w");
    if (!f) {
      fprintf(stderr, "mpi_traffic: cannot write %s\n", path);
    } else {
      fprintf(f, "{\"rank\": %d, \"size\": %d, \"functions\": {", rank, size);
      int first = 1;
      for (int k = 0; k < kCount; ++k) {
        if (!calls[k]) continue;
        fprintf(f, "%s\n  \"%s\": {\"calls\": %lld, \"bytes\": %lld, \"seconds\": %.9f}",
                first ? "" : ",", kNames[k], calls[k], bytes[k], seconds[k]);
        first = 0;
      }
      fprintf(f, "\n}, \"peers\": {");
      first = 1;
      for (int d = 0; d < kMaxPeers && d < size; ++d) {
        if (!peer_calls[d]) continue;
        fprintf(f, "%s\n  \"%d\": {\"calls\": %lld, \"bytes\": %lld}", first ? "" : ",", d,
                peer_calls[d], peer_bytes[d]);
        first = 0;
      }
      fprintf(f, "\n}, \"sites\": [");
      for (int k = 0; k < n_sites; ++k) {
        fprintf(f, "%s\n  {\"function\": \"%s\", \"calls\": %lld, \"frames\": [", k ? "," : "",
                kNames[sites[k].function], sites[k].calls);
        for (int d = 0; d < sites[k].depth; ++d) {
          Dl_info info;
          if (dladdr(sites[k].pc[d], &info) && info.dli_fname) {
            /* the return address points after the call: -1 names the call's line */
            fprintf(f, "%s[\"%s\", %lld]", d ? ", " : "", info.dli_fname,
                    (long long)((uintptr_t)sites[k].pc[d] - (uintptr_t)info.dli_fbase - 1));
          } else {
            fprintf(f, "%s[\"?\", 0]", d ? ", " : "");
          }
        }
        fprintf(f, "]}");
      }
      fprintf(f, "\n]}\n");
      fclose(f);
    }
    free(path);
  }
  return PMPI_Finalize();
}
