# skid-view (docs/view.md): the live view, a client of the daemon's Watch stream that serves a
# web page and the Foxglove WebSocket protocol. A process of its own; gRPC comes in only
# through skid_operator_proto (programs/operator_api), Boost.Beast (header-only, libboost-dev)
# serves.
find_package(Boost 1.74 REQUIRED)

# The page's files, compiled in (embed_assets.cmake).
set(_web "${CMAKE_CURRENT_SOURCE_DIR}/web")
set(_assets "${CMAKE_CURRENT_BINARY_DIR}/generated/page_assets.cpp")
# PATH|FILE|TYPE, comma-separated (a ';' would split the command's arguments).
set(_asset_list "/|${_web}/index.html|text/html,/index.html|${_web}/index.html|text/html,\
/view.js|${_web}/view.js|text/javascript,/view.css|${_web}/view.css|text/css")
add_custom_command(OUTPUT "${_assets}"
  COMMAND "${CMAKE_COMMAND}" -E make_directory "${CMAKE_CURRENT_BINARY_DIR}/generated"
  COMMAND "${CMAKE_COMMAND}" "-DOUT=${_assets}" "-DFILES=${_asset_list}"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake"
  DEPENDS "${_web}/index.html" "${_web}/view.js" "${_web}/view.css"
          "${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake"
  COMMENT "skid-view: embedding the page" VERBATIM)

# Everything but main(): the tests link it.
add_library(skid_view STATIC status_json.cpp foxglove_protocol.cpp watch_client.cpp ws_session.cpp
            page_session.cpp foxglove_session.cpp view_hub.cpp http_server.cpp "${_assets}")
target_include_directories(skid_view PUBLIC ${PROJECT_SOURCE_DIR}/programs)
target_link_libraries(skid_view PUBLIC skid_operator_proto Boost::boost nlohmann_json::nlohmann_json
                      Threads::Threads)

add_executable(skid-view main.cpp)
target_link_libraries(skid-view PRIVATE skid_view skid_cli skid_version CLI11::CLI11)
