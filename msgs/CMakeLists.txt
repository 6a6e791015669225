# msgs: the IDL messages of the DDS service, compiled by Cyclone's idlc into C. The generated C is
# compiled once, into the static library mpdm_msgs (idlc_generate alone makes an INTERFACE
# library whose sources every consumer would recompile).
find_package(CycloneDDS REQUIRED)

# Types are final (the layout is fixed; no XTypes evolution between our own nodes is needed).
idlc_generate(TARGET mpdm_msgs_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/mpdm_msgs.idl
              DEFAULT_EXTENSIBILITY final)
get_target_property(mpdm_msgs_generated mpdm_msgs_idl INTERFACE_SOURCES)

# Not mpdm_add_library: the generated C is not ours, so it gets none of our (C++) warning flags,
# and its header is a system header for C++ consumers (it is C, not written for -Wpedantic C++).
add_library(mpdm_msgs STATIC ${mpdm_msgs_generated})
add_library(mpdm::msgs ALIAS mpdm_msgs)
add_dependencies(mpdm_msgs mpdm_msgs_idl_generate)
set_target_properties(mpdm_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(mpdm_msgs PRIVATE -w)
target_include_directories(mpdm_msgs SYSTEM PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
target_link_libraries(mpdm_msgs PUBLIC CycloneDDS::ddsc)
