// Atomic output files and checked input files (io_internal.h).
#include "core/error.h"
#include "io/io_internal.h"

#include <cerrno>
#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace sbr {
namespace io {

namespace {
constexpr size_t kBufBytes = size_t(1) << 20;
}

AtomicFile::~AtomicFile()
{
    if (Fd_ >= 0) ::close(Fd_);
    if (!Temp_.empty()) ::unlink(Temp_.c_str());
    std::free(Buf_);
}

sbr_result AtomicFile::Error(const char* What, int Errno)
{
    return Fail(SBR_ERROR_IO, "%s: %s %s: %s", Fn_, What, Path_.c_str(), std::strerror(Errno));
}

sbr_result AtomicFile::Open(const char* Fn, const char* Path)
{
    Fn_ = Fn;
    Path_ = Path;
    if (Path_.empty()) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the path is empty", Fn);
    struct stat St;
    if (::stat(Path, &St) == 0 && !S_ISREG(St.st_mode))
        return Fail(SBR_ERROR_IO, "%s: cannot write %s: %s", Fn, Path,
                    S_ISDIR(St.st_mode) ? "it is a directory" : "it is not a regular file");
    size_t Slash = Path_.find_last_of('/');
    Dir_ = Slash == std::string::npos ? "." : Slash == 0 ? "/" : Path_.substr(0, Slash);
    std::string Name = Slash == std::string::npos ? Path_ : Path_.substr(Slash + 1);
    if (Name.empty()) return Fail(SBR_ERROR_IO, "%s: cannot write %s: it names a directory", Fn, Path);
    std::string Template = (Slash == std::string::npos ? std::string() : Path_.substr(0, Slash + 1)) + "." + Name +
                           ".tmp-XXXXXX";
    std::vector<char> T(Template.begin(), Template.end());
    T.push_back('\0');
    Fd_ = ::mkstemp(T.data());
    if (Fd_ < 0)
        return Fail(SBR_ERROR_IO, "%s: cannot create a file in %s (writing %s): %s", Fn, Dir_.c_str(), Path,
                    std::strerror(errno));
    Temp_ = T.data();
    // mkstemp makes the file private (0600); give it the usual permissions (0666 minus umask).
    mode_t Mask = ::umask(0);
    ::umask(Mask);
    ::fchmod(Fd_, 0666 & ~Mask);
    Buf_ = static_cast<uint8_t*>(std::malloc(kBufBytes));
    if (!Buf_) return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: out of memory", Fn);
    return SBR_OK;
}

sbr_result AtomicFile::Flush()
{
    size_t Done = 0;
    while (Done < Used_)
    {
        ssize_t N = ::write(Fd_, Buf_ + Done, Used_ - Done);
        if (N < 0 && errno == EINTR) continue;
        if (N <= 0) return Error("cannot write", N < 0 ? errno : ENOSPC);
        Done += size_t(N);
    }
    Used_ = 0;
    return SBR_OK;
}

sbr_result AtomicFile::Write(const void* Data, size_t Bytes)
{
    const uint8_t* P = static_cast<const uint8_t*>(Data);
    while (Bytes)
    {
        size_t N = std::min(Bytes, kBufBytes - Used_);
        std::memcpy(Buf_ + Used_, P, N);
        Used_ += N;
        P += N;
        Bytes -= N;
        if (Used_ == kBufBytes)
            if (sbr_result R = Flush()) return R;
    }
    return SBR_OK;
}

sbr_result AtomicFile::WriteAt(uint64_t Offset, const void* Data, size_t Bytes)
{
    if (sbr_result R = Flush()) return R;
    const uint8_t* P = static_cast<const uint8_t*>(Data);
    while (Bytes)
    {
        ssize_t N = ::pwrite(Fd_, P, Bytes, off_t(Offset));
        if (N < 0 && errno == EINTR) continue;
        if (N <= 0) return Error("cannot write", N < 0 ? errno : ENOSPC);
        P += N;
        Offset += uint64_t(N);
        Bytes -= size_t(N);
    }
    return SBR_OK;
}

sbr_result AtomicFile::Commit(bool Sync)
{
    if (sbr_result R = Flush()) return R;
    if (Sync && ::fsync(Fd_) != 0) return Error("cannot sync", errno);
    int Fd = Fd_;
    Fd_ = -1;
    if (::close(Fd) != 0) return Error("cannot write", errno);
    if (::rename(Temp_.c_str(), Path_.c_str()) != 0) return Error("cannot replace", errno);
    Temp_.clear();
    if (Sync)
    {
        // The rename itself is durable only once the folder is synced.
        int D = ::open(Dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (D >= 0)
        {
            ::fsync(D);
            ::close(D);
        }
    }
    return SBR_OK;
}

InputFile::~InputFile()
{
    if (Fd_ >= 0) ::close(Fd_);
}

sbr_result InputFile::Open(const char* Fn, const char* Path)
{
    Fn_ = Fn;
    Path_ = Path;
    Fd_ = ::open(Path, O_RDONLY | O_CLOEXEC);
    if (Fd_ < 0) return Fail(SBR_ERROR_IO, "%s: cannot open %s: %s", Fn, Path, std::strerror(errno));
    struct stat St;
    if (::fstat(Fd_, &St) != 0) return Fail(SBR_ERROR_IO, "%s: cannot read %s: %s", Fn, Path, std::strerror(errno));
    if (S_ISDIR(St.st_mode)) return Fail(SBR_ERROR_IO, "%s: cannot read %s: it is a directory", Fn, Path);
    if (!S_ISREG(St.st_mode)) return Fail(SBR_ERROR_IO, "%s: cannot read %s: not a regular file", Fn, Path);
    Size_ = uint64_t(St.st_size);
#if defined(POSIX_FADV_SEQUENTIAL)
    ::posix_fadvise(Fd_, 0, 0, POSIX_FADV_SEQUENTIAL);
#endif
    return SBR_OK;
}

sbr_result InputFile::Read(void* Dst, size_t Bytes)
{
    uint8_t* P = static_cast<uint8_t*>(Dst);
    while (Bytes)
    {
        ssize_t N = ::read(Fd_, P, std::min<size_t>(Bytes, size_t(1) << 30));
        if (N < 0 && errno == EINTR) continue;
        if (N < 0) return Fail(SBR_ERROR_IO, "%s: cannot read %s: %s", Fn_, Path_.c_str(), std::strerror(errno));
        if (N == 0) return Fail(SBR_ERROR_CORRUPT, "%s: %s ends early (truncated?)", Fn_, Path_.c_str());
        P += N;
        Bytes -= size_t(N);
    }
    return SBR_OK;
}

sbr_result InputFile::Seek(uint64_t Offset)
{
    if (Offset > Size_ || ::lseek(Fd_, off_t(Offset), SEEK_SET) < 0)
        return Fail(SBR_ERROR_IO, "%s: cannot seek in %s: %s", Fn_, Path_.c_str(), std::strerror(errno));
    return SBR_OK;
}

sbr_result CheckSceneValid(const char* Fn, const sbr_svo* S, const char* What)
{
    const sbr_result R = SBR_ValidateScene(S);
    if (R == SBR_OK) return SBR_OK;
    const std::string Why = SBR_GetLastError();
    if (R == SBR_ERROR_OUT_OF_MEMORY) return Fail(R, "%s: out of memory checking the scene: %s", Fn, Why.c_str());
    return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s", Fn, What, Why.c_str());
}

} // namespace io
} // namespace sbr
