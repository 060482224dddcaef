#include "app/mpi.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <initializer_list>
#include <iostream>
#include <stdexcept>
#include <string>
#include <thread>

#include "adaptune/src/config_error.h"

#ifdef ADAPTUNE_WITH_MPI
#include <mpi.h>
#endif

namespace adaptune::cli::mpi {
namespace {

// The rank and size a launcher gives this process, from its environment (Open MPI's mpirun,
// PMI as MPICH's and Slurm's srun set it): what a process that does not initialise MPI knows.
void LauncherRankAndSize(int* rank, int* size) {
  auto number = [](std::initializer_list<const char*> names) -> int {
    for (const char* n : names)
      if (const char* v = std::getenv(n)) return std::atoi(v);
    return -1;
  };
  const int s = number({"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "SLURM_STEP_NUM_TASKS"});
  const int r = number({"OMPI_COMM_WORLD_RANK", "PMI_RANK", "SLURM_PROCID"});
  *size = s > 1 ? s : 1;
  *rank = s > 1 && r >= 0 ? r : 0;
}

}  // namespace

#ifdef ADAPTUNE_WITH_MPI

namespace {

// Tags: rank 0 -> worker: an item, or the end; worker -> rank 0: a result.
constexpr int kTagItem = 1, kTagStop = 2, kTagResult = 3;
// The status byte of a result: the item's result, an error, or bad input (path, NUL, message).
constexpr uint8_t kItemFailed = 0, kItemOk = 1, kItemConfigError = 2;

int g_rank = 0, g_size = 1;
bool g_initialised = false;

void Send(const std::string& bytes, int dest, int tag) {
  if (bytes.size() > static_cast<size_t>(INT32_MAX))
    throw std::runtime_error("a work item of more than 2 GiB");
  MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD);
}

// Waits for a message from `source` (or MPI_ANY_SOURCE) without spinning: MPI_Probe busy-polls
// a core (Open MPI), which on a node with more ranks than cores, or while rank 0 runs its
// serial part, takes the core from the ranks that compute. Polls with a sleep that grows from
// 20 us to `max_sleep_us`: a work item costs milliseconds (a map run) to a second (a tuning
// point), so the added latency is small.
void Wait(int source, MPI_Status* status, long max_sleep_us) {
  long sleep_us = 20;
  for (;;) {
    int flag = 0;
    MPI_Iprobe(source, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, status);
    if (flag) return;
    std::this_thread::sleep_for(std::chrono::microseconds(sleep_us));
    sleep_us = std::min(2 * sleep_us, max_sleep_us);
  }
}

// Receives one message from `source` (or MPI_ANY_SOURCE) with any tag.
std::string Receive(int source, MPI_Status* status, long max_sleep_us) {
  Wait(source, status, max_sleep_us);
  int n = 0;
  MPI_Get_count(status, MPI_BYTE, &n);
  std::string bytes(static_cast<size_t>(n), '\0');
  MPI_Recv(bytes.data(), n, MPI_BYTE, status->MPI_SOURCE, status->MPI_TAG, MPI_COMM_WORLD,
           MPI_STATUS_IGNORE);
  return bytes;
}

}  // namespace

bool Built() { return true; }
int Rank() { return g_rank; }
int Size() { return g_size; }

RemoteBatch Distributor() {
  if (!IsDistributing()) return {};
  return [](const std::vector<std::string>& items) {
    std::vector<std::string> results(items.size());
    size_t next = 0, received = 0;
    // An item goes out as its index (8 bytes) and its bytes; a result comes back as the index,
    // an ok byte and the result (or the error message).
    auto hand_out = [&](int worker) {
      ByteWriter w;
      w.Put<uint64_t>(next);
      Send(w.str() + items[next], worker, kTagItem);
      ++next;
    };
    for (int r = 1; r < g_size && next < items.size(); ++r) hand_out(r);
    // After a failure no more items go out, but every item handed out is still received, so
    // that no worker is left blocked in a send (a result above the eager limit) when rank 0
    // stops the job; the first failure is thrown then.
    size_t answered = 0;
    std::exception_ptr failure;
    while (answered < next) {
      MPI_Status st;
      const std::string msg = Receive(MPI_ANY_SOURCE, &st, 500);
      ++answered;
      ByteReader in(msg);
      const auto index = in.Get<uint64_t>();
      const auto status = in.Get<uint8_t>();
      std::string body = msg.substr(sizeof(uint64_t) + 1);
      if (failure) continue;
      if (status == kItemConfigError) {
        // Bad input met on a worker is bad input (exit 2), as it would be on rank 0.
        const size_t cut = body.find('\0');
        failure = std::make_exception_ptr(ConfigError(
            body.substr(0, cut), cut == std::string::npos ? body : body.substr(cut + 1)));
        continue;
      }
      if (status != kItemOk) {
        failure = std::make_exception_ptr(
            std::runtime_error("rank " + std::to_string(st.MPI_SOURCE) + " failed on item " +
                               std::to_string(index) + ": " + body));
        continue;
      }
      if (index >= items.size() || !results[index].empty()) {
        failure = std::make_exception_ptr(
            std::runtime_error("rank " + std::to_string(st.MPI_SOURCE) +
                               " returned an unexpected item " + std::to_string(index)));
        continue;
      }
      results[index] = std::move(body);
      ++received;
      if (next < items.size()) hand_out(st.MPI_SOURCE);
    }
    if (failure) std::rethrow_exception(failure);
    if (received != items.size())
      throw std::logic_error("a distributed batch ended with " + std::to_string(received) + " of " +
                             std::to_string(items.size()) + " results");
    return results;
  };
}

int Serve(const std::function<std::string(const std::string& item)>& run) {
  for (;;) {
    MPI_Status st;
    const std::string msg = Receive(0, &st, 5000);
    if (st.MPI_TAG == kTagStop) return 0;
    ByteReader in(msg);
    const auto index = in.Get<uint64_t>();
    ByteWriter out;
    out.Put<uint64_t>(index);
    std::string result;
    uint8_t status = kItemOk;
    try {
      result = run(msg.substr(sizeof(uint64_t)));
    } catch (const ConfigError& e) {
      status = kItemConfigError;
      result = e.path() + '\0' + e.what();
    } catch (const std::exception& e) {
      status = kItemFailed;
      result = e.what();
    }
    out.Put<uint8_t>(status);
    Send(out.str() + result, 0, kTagResult);
  }
}

Session::Session(int* argc, char*** argv, bool distributed) {
  if (!distributed) {
    LauncherRankAndSize(&g_rank, &g_size);
    return;
  }
  int provided = 0;
  // Only the main thread calls MPI (oneTBB's workers never do).
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  g_initialised = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_size);
  if (IsWorker()) std::cerr.rdbuf(nullptr);  // rank 0 says it (see the destructor)
}

bool Initialised() { return g_initialised; }

Session::~Session() {
  if (!g_initialised) return;
  if (IsWorker() && exit_code_ != 0) {
    // The same command failed here (rank 0 reports its own failure): end the whole job.
    std::fprintf(stderr,
                 "adaptune: rank %d failed (exit code %d); ending the job (rank 0 says why; a "
                 "failure of this rank alone shows with mpirun -np 1)\n",
                 g_rank, exit_code_);
    MPI_Abort(MPI_COMM_WORLD, exit_code_);
  }
  if (IsDistributing())
    for (int r = 1; r < g_size; ++r) Send("", r, kTagStop);
  MPI_Finalize();
}

#else  // without MPI: one process (main refuses it under a launcher of several)

namespace {
int g_rank = 0, g_size = 1;
}  // namespace

bool Built() { return false; }
int Rank() { return g_rank; }
int Size() { return g_size; }
RemoteBatch Distributor() { return {}; }
int Serve(const std::function<std::string(const std::string&)>&) {
  throw std::logic_error("mpi::Serve in a build without MPI");
}
bool Initialised() { return false; }
Session::Session(int*, char***, bool) { LauncherRankAndSize(&g_rank, &g_size); }
Session::~Session() {}

#endif

}  // namespace adaptune::cli::mpi
