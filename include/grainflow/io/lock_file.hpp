#pragma once
// An advisory lock file: `<path>` created exclusively (O_CREAT | O_EXCL)
// holding "<pid> <host>" of its holder, removed when the holder releases it.
// A lock whose holder is a process of this host that no longer exists is
// stale and taken over; a holder on another host cannot be checked and is
// assumed alive. POSIX only (Linux, macOS).
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>

#include <fcntl.h>
#include <sys/types.h>
#include <unistd.h>

namespace grainflow::io {

/// This machine's host name ("unknown" if it cannot be read).
inline std::string host_name() {
    char buf[256] = {};
    if (::gethostname(buf, sizeof buf - 1) != 0) return "unknown";
    return buf;
}

/// Who holds a lock file, as written in it.
struct LockHolder {
    long pid = 0;
    std::string host;
    int error = 0;  ///< the errno when the lock file could not be created (then no holder: pid 0)
    /// Whether the holder may still be running (false only when it is a
    /// process of this host that does not exist).
    bool alive() const {
        if (host != host_name()) return true;
        if (pid <= 0) return false;
        return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH;
    }
    std::string describe() const { return "process " + std::to_string(pid) + " on " + host; }
};

/// The holder written in lock file `path`, if it can be read.
inline std::optional<LockHolder> read_lock(const std::string& path) {
    std::ifstream is(path);
    if (!is) return std::nullopt;
    LockHolder h;
    if (!(is >> h.pid >> h.host)) return std::nullopt;
    return h;
}

/// A held lock; releasing (or destroying) it removes the file.
class LockFile {
public:
    LockFile() = default;
    LockFile(const LockFile&) = delete;
    LockFile& operator=(const LockFile&) = delete;
    LockFile(LockFile&& o) noexcept : path_(std::exchange(o.path_, {})) {}
    LockFile& operator=(LockFile&& o) noexcept {
        if (this != &o) {
            release();
            path_ = std::exchange(o.path_, {});
        }
        return *this;
    }
    ~LockFile() { release(); }

    bool held() const { return !path_.empty(); }
    const std::string& path() const { return path_; }
    void release() {
        if (!path_.empty()) ::unlink(path_.c_str());
        path_.clear();
    }

    /// Takes the lock at `path`, or returns the live holder that has it. A
    /// stale lock (its holder gone) is removed and taken. A lock file being
    /// written (empty for a moment) counts as held by an unknown holder.
    static std::pair<LockFile, std::optional<LockHolder>> try_acquire(const std::string& path) {
        for (int attempt = 0; attempt < 2; ++attempt) {
            const int fd = ::open(path.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0644);
            if (fd >= 0) {
                const std::string text = std::to_string(static_cast<long>(::getpid())) + " " + host_name() + "\n";
                // a short write leaves a file others read as "being written": still ours
                [[maybe_unused]] const auto written = ::write(fd, text.data(), text.size());
                ::close(fd);
                LockFile l;
                l.path_ = path;
                return {std::move(l), std::nullopt};
            }
            if (errno != EEXIST) {
                const int e = errno;
                return {LockFile{}, LockHolder{0, "(cannot create " + path + ": " + std::strerror(e) + ")", e}};
            }
            const auto h = read_lock(path);
            if (!h) return {LockFile{}, LockHolder{0, "(a holder writing " + path + ")", 0}};
            if (h->alive()) return {LockFile{}, *h};
            ::unlink(path.c_str());  // stale: its holder is gone
        }
        return {LockFile{}, read_lock(path).value_or(LockHolder{0, "?", 0})};
    }

private:
    std::string path_;
};

}  // namespace grainflow::io
