// The one project header that includes Boost.Asio. Every other file reaches Asio through it,
// never through <boost/asio.hpp> directly.
//
// Why a wrapper: Boost 1.74's Asio uses std::exchange without including <utility>; in C++20
// mode on GCC 12 nothing else pulls that header in first, and the build breaks. Including
// <utility> here, before Asio, fixes it in one place.
#pragma once

#include <utility>  // must come before <boost/asio.hpp>, see above

#include <boost/asio.hpp>

namespace ground::io {

namespace asio = boost::asio;

}  // namespace ground::io
