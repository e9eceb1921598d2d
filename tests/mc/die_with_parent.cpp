// test_mc dies with the process that started it (ctest, a shell): its McCli tests run long
// campaigns and rigs in process, and a killed ctest must not leave them spinning. Its own
// rig children follow it (mc::spawn_child).
#include <signal.h>
#include <sys/prctl.h>

namespace {
[[maybe_unused]] const bool kDiesWithParent = ::prctl(PR_SET_PDEATHSIG, SIGKILL) == 0;
}  // namespace
