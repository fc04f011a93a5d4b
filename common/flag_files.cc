#include "common/flag_files.h"

#include <fstream>
#include <sstream>

namespace voxel {

StatusOr<std::string> ReadFlagFile(const std::string& flag, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return InvalidArgument(flag + " " + path + ": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return InvalidArgument(flag + " " + path + ": cannot be read");
  return text.str();
}

StatusOr<std::string> ReadFlagPem(const std::string& flag, const std::string& path,
                                  const std::string& block) {
  ASSIGN_OR_RETURN(std::string pem, ReadFlagFile(flag, path));
  if (pem.find("-----BEGIN ") == std::string::npos || pem.find(block) == std::string::npos)
    return InvalidArgument(flag + " " + path + ": no PEM " + block + " in the file");
  return pem;
}

}  // namespace voxel
