// Whole-file reading with the reason of a failure, and atomic writing (see mend/io/files.h).
#include "mend/io/files.h"

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace mend::io {
namespace {

std::string reason() { return std::strerror(errno); }

/// Closes a descriptor when it goes out of scope.
class Descriptor {
  public:
    explicit Descriptor(int fd) : fd_(fd) {}
    ~Descriptor() {
        if (fd_ >= 0) ::close(fd_);
    }
    Descriptor(const Descriptor&) = delete;
    Descriptor& operator=(const Descriptor&) = delete;
    int get() const { return fd_; }
    /// Closes now; false (errno set) when the close reports an error (a delayed write error).
    bool close() {
        const int fd = fd_;
        fd_ = -1;
        return ::close(fd) == 0;
    }

  private:
    int fd_;
};

/// Writes every byte (retrying short writes and EINTR); false with errno set on failure.
bool writeAll(int fd, const uint8_t* data, std::size_t size) {
    while (size > 0) {
        const ssize_t written = ::write(fd, data, size);
        if (written < 0) {
            if (errno == EINTR) continue;
            return false;
        }
        data += written;
        size -= static_cast<std::size_t>(written);
    }
    return true;
}

/// The directory part of a path ("." when it has none) and the file name.
void splitPath(const std::string& path, std::string& directory, std::string& name) {
    const std::size_t slash = path.find_last_of('/');
    if (slash == std::string::npos) {
        directory = ".";
        name = path;
    } else {
        directory = slash == 0 ? "/" : path.substr(0, slash);
        name = path.substr(slash + 1);
    }
}

/// The file a write to `path` replaces: the target of a symbolic link, else the path itself.
std::string resolveTarget(const std::string& path) {
    struct stat link;
    if (::lstat(path.c_str(), &link) != 0 || !S_ISLNK(link.st_mode)) return path;
    char resolved[PATH_MAX];
    if (::realpath(path.c_str(), resolved)) return resolved;
    return path;  // a dangling link: rename replaces the link itself
}

/// A new, empty, private file beside `target`; its path goes to `temporary`.
int createTemporary(const std::string& target, std::string& temporary) {
    std::string directory, name;
    splitPath(target, directory, name);
    if (name.empty()) throw WriteError("cannot write " + target + ": the path names a directory");
    std::string pattern = directory + "/." + name + ".mend-XXXXXX";
    const int fd = ::mkstemp(pattern.data());
    if (fd < 0) throw WriteError("cannot write " + target + ": cannot create a file in " + directory + ": " + reason());
    temporary = pattern;
    return fd;
}

/// A file the user may not write is not replaced either (renaming over it would be allowed).
void refuseWriteProtected(const std::string& path, const std::string& target) {
    if (::access(target.c_str(), F_OK) == 0 && ::access(target.c_str(), W_OK) != 0)
        throw WriteError("cannot write " + path + ": " + reason());
}

mode_t newFileMode(const struct stat* existing) {
    if (existing) return existing->st_mode & 07777;
    const mode_t mask = ::umask(0);
    ::umask(mask);
    return 0666 & ~mask;
}

}  // namespace

FileBytes readFile(const std::string& path) {
    const Descriptor fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
    if (fd.get() < 0) throw InputError("cannot open " + path + ": " + reason());
    struct stat status;
    if (::fstat(fd.get(), &status) != 0) throw InputError("cannot read " + path + ": " + reason());
    if (S_ISDIR(status.st_mode)) throw InputError("cannot read " + path + ": it is a directory, not a file");
    // A regular file's size is known (one byte more sees its end in one read); pipes, FIFOs and
    // devices are read until they end. Uninitialised buffers: zero-filling tens of megabytes
    // only to overwrite them costs time.
    FileBytes file;
    std::size_t capacity = S_ISREG(status.st_mode) ? static_cast<std::size_t>(status.st_size) + 1 : 65536;
    file.data.reset(new uint8_t[capacity]);
    while (true) {
        if (file.size == capacity) {
            std::unique_ptr<uint8_t[]> larger(new uint8_t[capacity * 2]);
            std::memcpy(larger.get(), file.data.get(), file.size);
            file.data = std::move(larger);
            capacity *= 2;
        }
        const ssize_t got = ::read(fd.get(), file.data.get() + file.size, capacity - file.size);
        if (got < 0) {
            if (errno == EINTR) continue;
            throw InputError("cannot read " + path + ": " + reason());
        }
        if (got == 0) break;
        file.size += static_cast<std::size_t>(got);
    }
    return file;
}

void checkWritable(const std::string& path) {
    if (path.empty()) throw WriteError("cannot write an output with an empty path");
    const std::string target = resolveTarget(path);
    struct stat status;
    if (::stat(target.c_str(), &status) == 0) {
        if (S_ISDIR(status.st_mode)) throw WriteError("cannot write " + path + ": it is a directory");
        if (!S_ISREG(status.st_mode)) {
            // A pipe or device is written in place: it must open for writing.
            const int fd = ::open(target.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC);
            if (fd < 0 && errno != ENXIO) throw WriteError("cannot write " + path + ": " + reason());
            if (fd >= 0) ::close(fd);
            return;
        }
    }
    refuseWriteProtected(path, target);
    std::string temporary;
    const int fd = createTemporary(target, temporary);
    ::close(fd);
    ::unlink(temporary.c_str());
}

void writeFileAtomically(const std::string& path, const uint8_t* data, std::size_t size) {
    if (path.empty()) throw WriteError("cannot write an output with an empty path");
    const std::string target = resolveTarget(path);
    struct stat existing;
    const bool exists = ::stat(target.c_str(), &existing) == 0;
    if (exists && S_ISDIR(existing.st_mode)) throw WriteError("cannot write " + path + ": it is a directory");
    if (exists && !S_ISREG(existing.st_mode)) {
        Descriptor fd(::open(target.c_str(), O_WRONLY | O_CLOEXEC));
        if (fd.get() < 0) throw WriteError("cannot write " + path + ": " + reason());
        if (!writeAll(fd.get(), data, size) || !fd.close()) throw WriteError("cannot write " + path + ": " + reason());
        return;
    }
    if (exists) refuseWriteProtected(path, target);
    std::string temporary;
    Descriptor fd(createTemporary(target, temporary));
    auto fail = [&](const std::string& what) {
        const std::string text = "cannot write " + path + ": " + what + reason();
        ::unlink(temporary.c_str());
        throw WriteError(text);
    };
    if (::fchmod(fd.get(), newFileMode(exists ? &existing : nullptr)) != 0) fail("");
    if (!writeAll(fd.get(), data, size)) fail("");
    if (::fsync(fd.get()) != 0) fail("");
    if (!fd.close()) fail("");
    if (::rename(temporary.c_str(), target.c_str()) != 0) fail("cannot rename the finished file over it: ");
    // The rename itself reaches the disk with the directory (best effort: some file systems
    // cannot sync a directory).
    std::string directory, name;
    splitPath(target, directory, name);
    const int directoryFd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (directoryFd >= 0) {
        ::fsync(directoryFd);
        ::close(directoryFd);
    }
}

}  // namespace mend::io
