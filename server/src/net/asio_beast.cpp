// Asio and Beast, compiled once for the whole project (as Beast's test/lib_asio.cpp and
// test/lib_beast.cpp do): every other TU is built with BOOST_ASIO_SEPARATE_COMPILATION and
// BOOST_BEAST_SEPARATE_COMPILATION and links this library (rovlab_asio).
#include <boost/asio/impl/src.hpp>
#include <boost/beast/src.hpp>
