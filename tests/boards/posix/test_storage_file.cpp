// StorageFile: whole-blob atomic replacement in a real folder, names, errors, the background
// writer, and crash safety (a writer killed at 1,000 random moments).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "solar/posix/storage_file.hpp"

namespace solar::posix::test {
namespace {

struct TempDir {
    std::filesystem::path path;
    TempDir() {
        path = std::filesystem::temp_directory_path() /
               ("solar_storage_" + std::to_string(::getpid()) + "_" +
                std::to_string(reinterpret_cast<std::uintptr_t>(this)));
        std::filesystem::create_directories(path);
    }
    ~TempDir() { std::filesystem::remove_all(path); }
};

std::vector<std::byte> blob(std::size_t n, std::uint8_t v) {
    return std::vector<std::byte>(n, std::byte{v});
}

TEST(StorageFile, WritesReadsRenamesRemoves) {
    TempDir dir;
    StorageFile s(dir.path.string());
    ASSERT_EQ(s.write("model.bin", blob(100, 1)), hal::Status::kOk);
    ASSERT_EQ(s.write("model.bin", blob(40, 2)), hal::Status::kOk);
    std::vector<std::byte> out(200);
    std::size_t size = 0;
    ASSERT_EQ(s.read("model.bin", out, size), hal::Status::kOk);
    EXPECT_EQ(size, 40u);
    EXPECT_EQ(out[39], std::byte{2});
    EXPECT_FALSE(std::filesystem::exists(dir.path / "model.bin.tmp"));
    std::vector<std::byte> small(10);
    std::vector<std::byte> counting(40);
    for (std::size_t i = 0; i < counting.size(); ++i) counting[i] = std::byte(i + 1);
    ASSERT_EQ(s.write("model.bin", counting), hal::Status::kOk);
    EXPECT_EQ(s.read("model.bin", small, size), hal::Status::kOverflow);
    EXPECT_EQ(size, 40u);
    EXPECT_TRUE(std::equal(small.begin(), small.end(), counting.begin()));  // the blob's head
    EXPECT_EQ(s.rename("model.bin", "model.bad-1"), hal::Status::kOk);
    EXPECT_EQ(s.read("model.bin", out, size), hal::Status::kNotFound);
    EXPECT_EQ(s.remove("model.bad-1"), hal::Status::kOk);
    EXPECT_EQ(s.remove("model.bad-1"), hal::Status::kNotFound);
    EXPECT_EQ(s.write("../escape", blob(1, 0)), hal::Status::kInvalidArgument);
    StorageFile missing("/nonexistent/folder");
    EXPECT_EQ(missing.write("a", blob(1, 0)), hal::Status::kIoError);
    ASSERT_EQ(missing.begin_write("a", blob(1, 0)), hal::Status::kOk);
    while (missing.poll_write() == hal::Status::kNotReady) std::this_thread::yield();
    EXPECT_EQ(missing.poll_write(), hal::Status::kIoError);  // the result is kept once idle
    EXPECT_EQ(missing.begin_write("../a", blob(1, 0)), hal::Status::kInvalidArgument);
}

bool holds(const std::vector<std::byte>& out, std::size_t size, std::size_t want, std::byte v) {
    return size == want && std::all_of(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(size),
                                       [v](std::byte b) { return b == v; });
}

// The control loop's save: begin_write returns while the writer thread works (a 64 MB blob
// takes the disk far longer than two calls), a second write waits its turn, and the result and
// the new bytes are there once poll_write stops answering kNotReady.
TEST(StorageFile, BeginWriteLeavesTheWriteToTheWriterThread) {
    TempDir dir;
    StorageFile s(dir.path.string());
    ASSERT_TRUE(s.background_active());
    const std::vector<std::byte> big = blob(64u << 20, 5);
    ASSERT_EQ(s.begin_write("m", big), hal::Status::kOk);
    EXPECT_EQ(s.poll_write(), hal::Status::kNotReady);
    EXPECT_EQ(s.begin_write("n", blob(8, 1)), hal::Status::kNotReady);  // one at a time
    int polls = 0;
    while (s.poll_write() == hal::Status::kNotReady) {
        ++polls;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    EXPECT_GT(polls, 0);
    EXPECT_EQ(s.poll_write(), hal::Status::kOk);
    std::vector<std::byte> out(big.size());
    std::size_t size = 0;
    ASSERT_EQ(s.read("m", out, size), hal::Status::kOk);
    EXPECT_TRUE(holds(out, size, big.size(), std::byte{5}));
    EXPECT_FALSE(std::filesystem::exists(dir.path / "n"));
}

// A plain write while a background one is in flight waits its turn (they would share the
// temporary): the second one is what stays, whole, and both report success.
TEST(StorageFile, AWriteDuringABackgroundWriteWaitsItsTurn) {
    TempDir dir;
    StorageFile s(dir.path.string());
    const std::vector<std::byte> big = blob(32u << 20, 3);
    ASSERT_EQ(s.begin_write("m", big), hal::Status::kOk);
    ASSERT_EQ(s.write("m", blob(1000, 4)), hal::Status::kOk);
    EXPECT_EQ(s.poll_write(), hal::Status::kOk);  // the background one finished first
    std::vector<std::byte> out(big.size());
    std::size_t size = 0;
    ASSERT_EQ(s.read("m", out, size), hal::Status::kOk);
    EXPECT_TRUE(holds(out, size, 1000, std::byte{4}));
    EXPECT_FALSE(std::filesystem::exists(dir.path / "m.tmp"));
}

// Shutting down with a save in flight finishes it (the program's last save is not lost).
TEST(StorageFile, DestroyingItFinishesTheWriteInFlight) {
    TempDir dir;
    const std::vector<std::byte> big = blob(16u << 20, 6);
    {
        StorageFile s(dir.path.string());
        ASSERT_EQ(s.begin_write("m", big), hal::Status::kOk);
    }
    StorageFile r(dir.path.string(), StorageFile::Completion::kInline);
    std::vector<std::byte> out(big.size());
    std::size_t size = 0;
    ASSERT_EQ(r.read("m", out, size), hal::Status::kOk);
    EXPECT_TRUE(holds(out, size, big.size(), std::byte{6}));
}

// A crash at any moment of a save (a kill; a power cut also loses the page cache, which only
// fsync covers): a child process replaces the model and is killed (SIGKILL) at a random moment
// within the time a whole write takes; the model there afterwards is the old one or the new
// one, whole, every time.
TEST(StorageFile, AWriteKilledAtAThousandRandomMomentsLeavesTheOldOrTheNewModel) {
    TempDir dir;
    constexpr std::size_t kBytes = 256 * 1024;
    StorageFile s(dir.path.string(), StorageFile::Completion::kInline);
    ASSERT_EQ(s.write("m", blob(kBytes, 0)), hal::Status::kOk);
    const auto child_write = [&](std::uint8_t v) {
        const pid_t pid = ::fork();
        if (pid == 0) {
            StorageFile c(dir.path.string(), StorageFile::Completion::kInline);
            const std::vector<std::byte> b = blob(kBytes, v);
            ::_exit(c.write("m", b) == hal::Status::kOk ? 0 : 1);
        }
        return pid;
    };
    // How long a whole write takes from fork to exit, so the kills spread over all of it.
    using Clock = std::chrono::steady_clock;
    std::vector<double> whole_us;
    for (int i = 0; i < 5; ++i) {
        const auto t0 = Clock::now();
        const pid_t pid = child_write(0);
        ASSERT_GT(pid, 0);
        int status = 0;
        ::waitpid(pid, &status, 0);
        ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
        whole_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    }
    std::sort(whole_us.begin(), whole_us.end());
    std::mt19937 rng(20261216);
    std::uniform_real_distribution<double> at_us(0, whole_us[2]);
    std::uint8_t current = 0;
    int kept_old = 0, got_new = 0, leftovers = 0, neither = 0;
    std::vector<std::byte> out(2 * kBytes);
    for (int i = 0; i < 1000; ++i) {
        const auto next = static_cast<std::uint8_t>(1 + i % 200);
        const pid_t pid = child_write(next);
        ASSERT_GT(pid, 0);
        std::this_thread::sleep_for(std::chrono::duration<double, std::micro>(at_us(rng)));
        ::kill(pid, SIGKILL);
        int status = 0;
        ::waitpid(pid, &status, 0);
        if (std::filesystem::exists(dir.path / "m.tmp")) ++leftovers;
        std::size_t size = 0;
        const hal::Status st = s.read("m", out, size);
        if (st == hal::Status::kOk && holds(out, size, kBytes, std::byte{current})) {
            ++kept_old;
        } else if (st == hal::Status::kOk && holds(out, size, kBytes, std::byte{next})) {
            ++got_new;
            current = next;
        } else {
            ++neither;
            ASSERT_EQ(s.write("m", blob(kBytes, current)), hal::Status::kOk);
        }
    }
    RecordProperty("kept_old", kept_old);
    RecordProperty("got_new", got_new);
    RecordProperty("interrupted_mid_write", leftovers);
    EXPECT_EQ(neither, 0);
    // The kills fell before, inside and after the write, or the test proved nothing.
    EXPECT_GT(kept_old, 0);
    EXPECT_GT(got_new, 0);
    EXPECT_GT(leftovers, 0);
}

TEST(StorageFile, AReaderNeverSeesAHalfWrittenBlob) {
    TempDir dir;
    StorageFile writer(dir.path.string());
    ASSERT_EQ(writer.write("m", blob(256 * 1024, 'A')), hal::Status::kOk);
    std::atomic<bool> done{false};
    std::atomic<int> mixed{0}, reads{0};
    std::thread reader([&] {
        StorageFile r(dir.path.string());
        std::vector<std::byte> out(256 * 1024);
        while (!done) {
            std::size_t size = 0;
            if (r.read("m", out, size) != hal::Status::kOk) continue;
            ++reads;
            for (std::size_t i = 1; i < size; ++i)
                if (out[i] != out[0]) {
                    ++mixed;
                    break;
                }
            if (size != out.size()) ++mixed;
        }
    });
    for (int i = 0; i < 100; ++i)
        ASSERT_EQ(writer.write("m", blob(256 * 1024, i % 2 ? 'B' : 'A')), hal::Status::kOk);
    done = true;
    reader.join();
    EXPECT_GT(reads.load(), 0);
    EXPECT_EQ(mixed.load(), 0);
}

TEST(StorageFile, TheWriteAfterACrashIsNotSpoiltByWhatLiesAtItsTemporaryName) {
    // Whatever is left at NAME.tmp (a write that died before its rename; here a link to another
    // file, which writing through would clobber and publish as a link) is replaced, not written
    // through: the next write publishes exactly the new bytes as a file and touches nothing else.
    TempDir dir;
    StorageFile s(dir.path.string());
    ASSERT_EQ(s.write("m", blob(8, 7)), hal::Status::kOk);
    {
        std::ofstream other(dir.path / "other", std::ios::binary);
        other << std::string(64, 'x');
    }
    std::filesystem::create_symlink(dir.path / "other", dir.path / "m.tmp");
    ASSERT_EQ(s.write("m", blob(16, 9)), hal::Status::kOk);
    EXPECT_FALSE(std::filesystem::is_symlink(dir.path / "m"));
    EXPECT_EQ(std::filesystem::file_size(dir.path / "other"), 64u);
    std::vector<std::byte> out(128);
    std::size_t size = 0;
    ASSERT_EQ(s.read("m", out, size), hal::Status::kOk);
    EXPECT_EQ(size, 16u);
    for (std::size_t i = 0; i < size; ++i) EXPECT_EQ(out[i], std::byte{9}) << i;
    EXPECT_FALSE(std::filesystem::exists(dir.path / "m.tmp"));
}

}  // namespace
}  // namespace solar::posix::test
