// The bigger versions of the edit tests (ctest -L slow): longer property runs and 10^6 edits.
#include "edit_reference.h"

using namespace edit_test;

TEST(EditSlow, PropertyAttributes200k) { PropertyRun(7, true, true, 200000, 1000, 4242, 0); }
TEST(EditSlow, PropertyGeometry256) { PropertyRun(8, false, false, 200000, 5000, 99, 0); }
