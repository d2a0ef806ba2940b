// Whole files in and out, for every reader and writer: reading names the reason a file cannot
// be read (and reads pipes), writing is atomic (a temporary file beside the target, flushed to
// disk, then renamed over it), so a failed write never leaves a partial file or touches the
// file that was there.
#pragma once

#include "mend/types.h"

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace mend::io {

/// Thrown when a file cannot be created or written.
class WriteError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

/// The bytes of a file, in an uninitialised buffer (one byte longer than `size`, at least).
struct FileBytes {
    std::unique_ptr<uint8_t[]> data;
    std::size_t size = 0;
};

/// The bytes of a file: a regular file, or a pipe, FIFO or character device read to its end.
/// Throws InputError naming the path and the reason (no such file, permission denied, is a
/// directory, ...).
FileBytes readFile(const std::string& path);

/// Throws WriteError (naming the path and the reason) unless `path` can be written: its
/// directory exists and takes a new file, and the path is not a directory. Creates and removes
/// a probe file in that directory, so it is meant for before long work, not for every write.
void checkWritable(const std::string& path);

/// Writes `size` bytes to `path` atomically: into a new file in the same directory, flushed
/// and synced to disk, then renamed over `path` (a symbolic link is followed: its target is
/// replaced; a file the user may not write is refused, as an in-place write would be). On any
/// failure the temporary file is removed and `path` is as it was. A path
/// that is not a regular file (a pipe, /dev/stdout, /dev/null) is written in place. The new
/// file gets the mode of the file it replaces, else 0666 less the umask. Throws WriteError.
void writeFileAtomically(const std::string& path, const uint8_t* data, std::size_t size);

}  // namespace mend::io
