/* The path rules for every file morphtable reads: regular files only, a size cap, no hanging on a FIFO, containment in a folder by realpath. */
#ifndef MT_CORE_INPUT_FILE_H
#define MT_CORE_INPUT_FILE_H

#include "core/error.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Every loader (meshes, replay scripts and recordings, the kiosk config, and
 * the loaders still to come: images, MTL) opens its files through here, and
 * `--kiosk --check` applies the same calls to every file a config names, so
 * "check passes" and "the loader accepts" can never disagree.
 *
 * The rules:
 *   - the path must name a regular file (after following symbolic links): a
 *     folder, FIFO, socket or device is refused with one line, and opening
 *     never blocks (O_NONBLOCK, so a FIFO without a writer cannot hang a
 *     service's ExecStartPre);
 *   - it may hold at most `max_bytes` (the format's own limit), so /dev/zero
 *     look-alikes and runaway files are refused before any byte is read;
 *   - files that a file refers to (a .gltf's buffers, an OBJ's MTL, a
 *     material's images) must resolve inside the referring file's folder:
 *     mt_path_within, by realpath, so a symbolic link cannot lead out.
 * Messages do not start with the path (the caller prefixes it, as
 * mesh_load and replay_read do), and go through mt_diag_set's sanitising. */

/* Opens `path` for reading by the rules above: *fd (O_RDONLY | O_CLOEXEC,
 * blocking again once it is known to be a regular file) and *size. Returns 0,
 * or with `d` saying why:
 *   MT_ERR_NOENT    no such file (or a path component is not a folder);
 *   MT_ERR_INVALID  a folder, FIFO, socket or device ("is a FIFO (named pipe),
 *                   not a regular file");
 *   MT_ERR_LIMIT    more than max_bytes;
 *   MT_ERR_IO       any other open/stat failure (permission denied, ...).
 * Thread-safe. */
int mt_input_open(const char *path, uint64_t max_bytes, int *fd, uint64_t *size, mt_diag_t *d);

/* mt_input_open, then the whole file into *data (malloc'd, one NUL after the
 * last byte; the caller frees it) and *len. Also MT_ERR_NOMEM, and MT_ERR_IO
 * when a read fails or the file shrinks meanwhile. An empty file is not an
 * error here (formats decide). Thread-safe. */
int mt_input_read(const char *path, uint64_t max_bytes, char **data, size_t *len, mt_diag_t *d);

/* What a non-regular file is, for messages: "a folder", "a FIFO (named pipe)",
 * "a socket", "a character device", "a block device", "not a regular file".
 * `mode` is a struct stat st_mode. Thread-safe. */
const char *mt_file_kind(unsigned mode);

/* Containment: true (0) when `path` resolves (realpath: symbolic links and
 * ".." followed) to `dir` itself or to something below it. With
 * `may_be_new`, `path` itself need not exist: its folder must, and is checked
 * instead (for a file about to be written, such as a capture). Returns 0,
 * MT_ERR_NOENT (`path`, or with may_be_new its folder, does not exist:
 * "folder 'shots/sub' does not exist"), MT_ERR_INVALID ("resolves outside
 * 'DIR'"), MT_ERR_RANGE (path too long) or MT_ERR_IO. Thread-safe. */
int mt_path_within(const char *dir, const char *path, bool may_be_new, mt_diag_t *d);

#endif
