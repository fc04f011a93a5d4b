#include "io/assimp_hazards.h"

#include <sys/types.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string_view>
#include <vector>

namespace voxel::io {
namespace {

constexpr size_t kHeadBytes = 1 << 20;

using Unique = std::unique_ptr<FILE, int (*)(FILE*)>;

std::string ReadAt(FILE* file, uint64_t offset, size_t n) {
  std::string bytes(n, '\0');
  if (fseeko(file, off_t(offset), SEEK_SET) != 0) return {};
  bytes.resize(std::fread(bytes.data(), 1, n, file));
  return bytes;
}

// Whitespace-separated tokens of `line`.
std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (true) {
    i = line.find_first_not_of(" \t\r", i);
    if (i == std::string_view::npos) return out;
    const size_t end = std::min(line.find_first_of(" \t\r", i), line.size());
    out.push_back(line.substr(i, end - i));
    i = end;
  }
}

bool ParseCount(std::string_view token, uint64_t& value) {
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  return ec == std::errc() && end == token.data() + token.size();
}

Status Broken(const std::string& path, const std::string& what) {
  return InvalidArgument("cannot load " + path + ": " + what);
}

// Every value of an element takes at least one byte, in ASCII and in binary.
Status CheckPly(std::string_view head, uint64_t file_size, const std::string& path) {
  uint64_t values = 0, count = 0, properties = 0;
  // At most file_size each, so the sum cannot overflow before it is checked.
  auto close_element = [&]() -> bool {
    const uint64_t per_element = std::max<uint64_t>(properties, 1);
    if (count > file_size / per_element) return false;
    values += count * per_element;
    return values <= file_size;
  };
  for (size_t line_start = 0;;) {
    const size_t eol = head.find('\n', line_start);
    if (eol == std::string_view::npos)
      return Broken(path, "the PLY header has no end_header line (truncated file?)");
    const std::vector<std::string_view> tokens = Tokens(head.substr(line_start, eol - line_start));
    line_start = eol + 1;
    if (tokens.empty()) continue;
    if (tokens[0] == "element") {
      if (!close_element()) break;
      count = 0;
      properties = 0;
      if (tokens.size() >= 3) ParseCount(tokens[2], count);  // unparsable: Assimp's to report
    } else if (tokens[0] == "property") {
      ++properties;
    } else if (tokens[0] == "end_header" && tokens.size() == 1) {
      if (!close_element()) break;
      const uint64_t data = file_size - line_start;
      if (values > data)
        return Broken(path, "the PLY data is truncated: the header declares " +
                                std::to_string(values) + " values, the file has " +
                                std::to_string(data) + " bytes after it");
      return Status::Ok();
    }
  }
  return Broken(path, "the PLY header declares more values than the file has bytes");
}

// The counts after the "OFF" keyword: each vertex and each face needs a number and a separator.
Status CheckOff(std::string_view head, uint64_t file_size, const std::string& path) {
  std::vector<std::string_view> tokens;
  size_t end = 0;
  for (size_t line_start = 0; tokens.size() < 3 && line_start < head.size();) {
    size_t eol = head.find('\n', line_start);
    if (eol == std::string_view::npos) eol = head.size();
    std::string_view line = head.substr(line_start, eol - line_start);
    line = line.substr(0, line.find('#'));
    for (std::string_view t : Tokens(line)) tokens.push_back(t);
    end = eol;
    line_start = eol + 1;
  }
  uint64_t vertices = 0, faces = 0;
  if (tokens.size() < 3 || tokens[0].find("OFF") == std::string_view::npos ||
      !ParseCount(tokens[1], vertices) || !ParseCount(tokens[2], faces))
    return Status::Ok();  // not the layout we know; Assimp gives the error
  const uint64_t data = file_size - std::min<uint64_t>(end, file_size);
  if (vertices > data || faces > data || vertices + faces > data / 2 + 1)
    return Broken(path, "the OFF header declares " + std::to_string(vertices) + " vertices and " +
                            std::to_string(faces) + " faces, the file has " + std::to_string(data) +
                            " bytes for them");
  return Status::Ok();
}

uint32_t LittleEndian32(std::string_view bytes, size_t at) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = v << 8 | uint8_t(bytes[at + size_t(i)]);
  return v;
}

// The 12-byte header's total length, then (version 2) each chunk's 8-byte header.
Status CheckGlb(FILE* file, std::string_view head, uint64_t file_size, const std::string& path) {
  if (head.size() < 12) return Broken(path, "the GLB header is truncated");
  const uint32_t version = LittleEndian32(head, 4);
  const uint64_t length = LittleEndian32(head, 8);
  if (length > file_size)
    return Broken(path, "the GLB header declares " + std::to_string(length) +
                            " bytes, the file has " + std::to_string(file_size));
  if (version != 2) return Status::Ok();
  for (uint64_t offset = 12; offset < length;) {
    const std::string chunk = ReadAt(file, offset, 8);
    if (chunk.size() < 8 || offset + 8 > length)
      return Broken(path, "a GLB chunk header is truncated");
    const uint64_t chunk_length = LittleEndian32(chunk, 0);
    if (offset + 8 + chunk_length > length)
      return Broken(path, "a GLB chunk of " + std::to_string(chunk_length) +
                              " bytes runs past the end of the file");
    offset += 8 + chunk_length;
  }
  return Status::Ok();
}

}  // namespace

Status CheckAssimpHazards(const std::string& path, uint64_t file_size) {
  Unique file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file) return InvalidArgument("cannot open " + path + ": " + std::strerror(errno));
  const std::string head = ReadAt(file.get(), 0, size_t(std::min<uint64_t>(file_size, kHeadBytes)));
  const std::string_view view(head);
  if (view.starts_with("ply")) return CheckPly(view, file_size, path);
  if (view.starts_with("glTF")) return CheckGlb(file.get(), view, file_size, path);
  // OFF files may start with comments; Assimp picks its OFF reader by the extension.
  if (view.find("OFF") < 64) return CheckOff(view, file_size, path);
  return Status::Ok();
}

}  // namespace voxel::io
