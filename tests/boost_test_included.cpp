// Boost.Test's implementation and main(), compiled once into a static library
// that every test module links, where Boost's compiled library is not at hand
// (GRAINFLOW_BOOST_TEST_HEADER_ONLY: the aarch64 cross build). Each module's
// BOOST_TEST_MODULE stays in its own file (it defines the module's init).
#include <boost/test/included/unit_test.hpp>
