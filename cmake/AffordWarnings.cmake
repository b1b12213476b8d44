# afford_target_options(<target>): the project's warning set (and -Werror when
# AFFORD_WERROR is on) and, with AFFORD_SANITIZE, ASan + UBSan. Set per
# target, never through global flags.
function(afford_target_options target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE
      -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow
      -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Wnull-dereference
      -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
      # GCC 12 reports a false -Wrestrict on `"literal" + std::string&&` at -O2
      # (GCC bug 105329): silence that one warning rather than uglify every message.
      target_compile_options(${target} PRIVATE -Wno-restrict)
    endif()
    if(AFFORD_WERROR)
      target_compile_options(${target} PRIVATE -Werror)
    endif()
    if(AFFORD_SANITIZE)
      target_compile_options(${target} PRIVATE -fsanitize=address,undefined
        -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
      target_link_options(${target} PRIVATE -fsanitize=address,undefined)
    endif()
  endif()
endfunction()
