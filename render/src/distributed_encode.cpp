// Distributed (wvol/distributed.h): a streaming encode's collectives over MPI ranks.
#include <cstdio>
#include <cstdlib>

#include "wvol/distributed.h"

#if WVOL_WITH_MPI
#include <mpi.h>
#endif

namespace wvol::render {
namespace {

#if WVOL_WITH_MPI

Status mpi_status(int rc, const char* what) {
    if (rc == MPI_SUCCESS) return Status::Ok();
    return Status(ErrorCode::kIo, std::string("MPI ") + what + " failed");
}

class MpiGroup final : public EncodeGroup {
public:
    MpiGroup(int rank, int size) : rank_(rank), size_(size) {}
    int rank() const override { return rank_; }
    int size() const override { return size_; }
    Status sum(uint64_t* v, size_t n) override {
        return mpi_status(MPI_Allreduce(MPI_IN_PLACE, v, int(n), MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD), "sum");
    }
    Status max(float* v, size_t n) override {
        return mpi_status(MPI_Allreduce(MPI_IN_PLACE, v, int(n), MPI_FLOAT, MPI_MAX, MPI_COMM_WORLD), "max");
    }
    Status min(uint32_t* v, size_t n) override {
        return mpi_status(MPI_Allreduce(MPI_IN_PLACE, v, int(n), MPI_UINT32_T, MPI_MIN, MPI_COMM_WORLD), "min");
    }
    Status all_gather(const double* v, size_t n, double* all) override {
        return mpi_status(MPI_Allgather(v, int(n), MPI_DOUBLE, all, int(n), MPI_DOUBLE, MPI_COMM_WORLD), "gather");
    }
    Status exclusive_sum(uint64_t v, uint64_t& below) override {
        below = 0;
        const int rc = MPI_Exscan(&v, &below, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
        if (rank_ == 0) below = 0;  // MPI leaves rank 0's undefined
        return mpi_status(rc, "scan");
    }
    Status gather_bytes(const std::vector<uint8_t>& mine, std::vector<uint8_t>& all) override {
        const int n = int(mine.size());
        std::vector<int> counts(static_cast<size_t>(size_)), displs(static_cast<size_t>(size_));
        int rc = MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
        if (rc != MPI_SUCCESS) return mpi_status(rc, "gather");
        uint64_t total = 0;
        for (int r = 0; r < size_; ++r) displs[size_t(r)] = int(total), total += uint64_t(counts[size_t(r)]);
        if (total > uint64_t(INT32_MAX)) return Status(ErrorCode::kTooLarge, "tables above 2 GiB to gather");
        all.assign(rank_ == 0 ? size_t(total) : 0, 0);
        rc = MPI_Gatherv(mine.data(), n, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, 0,
                         MPI_COMM_WORLD);
        return mpi_status(rc, "gather");
    }

private:
    int rank_, size_;
};

#endif

}  // namespace

#if WVOL_WITH_MPI

std::unique_ptr<EncodeGroup> Distributed::encode_group() { return std::make_unique<MpiGroup>(rank_, size_); }

std::string Distributed::broadcast(const std::string& from_rank0) {
    if (!active()) return from_rank0;
    uint64_t n = from_rank0.size();
    MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    std::string s = rank_ == 0 ? from_rank0 : std::string(size_t(n), '\0');
    MPI_Bcast(s.data(), int(n), MPI_CHAR, 0, MPI_COMM_WORLD);
    return s;
}

void Distributed::abort(const std::string& message) {
    std::fprintf(stderr, "%s%s\n", message.c_str(), rank_ > 0 ? (" (rank " + std::to_string(rank_) + ")").c_str() : "");
    std::fflush(stderr);
    if (active()) MPI_Abort(MPI_COMM_WORLD, 1);
    std::exit(1);
}

#else  // one rank, no MPI

std::unique_ptr<EncodeGroup> Distributed::encode_group() { return nullptr; }
std::string Distributed::broadcast(const std::string& from_rank0) { return from_rank0; }
void Distributed::abort(const std::string& message) {
    std::fprintf(stderr, "%s\n", message.c_str());
    std::exit(1);
}

#endif

}  // namespace wvol::render
