// Files that Assimp 5.2.5 (Debian bookworm) cannot be handed safely, rejected before it sees them.
// Found by truncating and mutating small test files: a PLY header without a terminated
// end_header line makes it loop forever or segfault; PLY and OFF arrays are sized by the header's
// counts before any data is read (a 60-byte OFF asked for 9 GB and 37 s); a GLB chunk longer than
// the file hangs. The checks look at the content, whatever the extension, and never reject a
// well-formed file: what they pass may still be refused by Assimp itself.
// Not covered: Assimp's Collada reader still hangs on non-numeric text in an index list (<p>)
// and segfaults on a <float_array> without its count attribute; FBX and 3DS were not fuzzed.
// Truncated files of every format the tests can write are safe.
#pragma once

#include <cstdint>
#include <string>

#include "common/status.h"

namespace voxel::io {

// Reads at most the first MiB of `path` (plus GLB chunk headers). INVALID_ARGUMENT naming the
// file and what is wrong; OK when nothing known to be dangerous was found.
Status CheckAssimpHazards(const std::string& path, uint64_t file_size);

}  // namespace voxel::io
