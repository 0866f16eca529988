// The correction's tests run OpenCV as `anatomirror` does (apps/anatomirror.cpp): without its
// own worker threads (whose TBB synchronisation ThreadSanitizer cannot see, `make test-tsan`).
#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>

namespace anatomirror::correct {
namespace {

class OneOpenCvThread : public testing::Environment {
 public:
  void SetUp() override { cv::setNumThreads(1); }
};
const testing::Environment* const kOneOpenCvThread = testing::AddGlobalTestEnvironment(new OneOpenCvThread);

}  // namespace
}  // namespace anatomirror::correct
