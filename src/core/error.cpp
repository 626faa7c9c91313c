#include "chainshift/error.h"

namespace chainshift {

const char* error_code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidInput: return "invalid input";
    case ErrorCode::kLimit: return "over a limit";
    case ErrorCode::kInvalidArgument: return "invalid argument";
    case ErrorCode::kInvalidPlan: return "invalid plan";
    case ErrorCode::kIo: return "file system";
    case ErrorCode::kVulkan: return "Vulkan";
    case ErrorCode::kUnsupported: return "unsupported";
  }
  return "unknown";
}

}  // namespace chainshift
