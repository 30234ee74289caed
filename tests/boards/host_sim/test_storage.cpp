// StorageFile: whole-blob atomic replacement in a real folder, names, errors.
#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include "sim_test_util.hpp"

namespace solar::host_sim::test {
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
    EXPECT_EQ(s.read("model.bin", small, size), hal::Status::kOverflow);
    EXPECT_EQ(size, 40u);
    EXPECT_EQ(s.rename("model.bin", "model.bad-1"), hal::Status::kOk);
    EXPECT_EQ(s.read("model.bin", out, size), hal::Status::kNotFound);
    EXPECT_EQ(s.remove("model.bad-1"), hal::Status::kOk);
    EXPECT_EQ(s.remove("model.bad-1"), hal::Status::kNotFound);
    EXPECT_EQ(s.write("../escape", blob(1, 0)), hal::Status::kInvalidArgument);
    StorageFile missing("/nonexistent/folder");
    EXPECT_EQ(missing.write("a", blob(1, 0)), hal::Status::kIoError);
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
}  // namespace solar::host_sim::test
