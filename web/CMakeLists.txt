# The browser viewer's page (nephele view, docs/viewer.md): three.js and esbuild from npm, pinned
# by package-lock.json and installed by `npm ci` into the build folder; the bundle is built here,
# never committed. Without node and npm the rest of nephele builds; `nephele view` then says the
# page is missing.
find_program(NEPHELE_NODE node)
find_program(NEPHELE_NPM npm)
if(NOT NEPHELE_NODE OR NOT NEPHELE_NPM)
  message(STATUS "nephele viewer: node or npm not found: the viewer's page (nephele view) is not built")
  return()
endif()

set(npm_dir ${CMAKE_CURRENT_BINARY_DIR}/npm)
set(page_dir ${CMAKE_CURRENT_BINARY_DIR}/page)
set(NEPHELE_VIEWER_NODE_MODULES ${npm_dir}/node_modules PARENT_SCOPE)
set(NEPHELE_VIEWER_NODE ${NEPHELE_NODE} PARENT_SCOPE)

add_custom_command(
  OUTPUT ${npm_dir}/node_modules/.package-lock.json
  COMMAND ${CMAKE_COMMAND} -E make_directory ${npm_dir}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
          ${npm_dir}
  COMMAND ${NEPHELE_NPM} ci --prefix ${npm_dir} --no-audit --no-fund --loglevel=error
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
  COMMENT "npm ci: three, esbuild, playwright-core (web/package-lock.json)"
  VERBATIM)

set(sources src/main.js src/shader.js src/camera.js src/physics.js src/flags.js)
list(TRANSFORM sources PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
add_custom_command(
  OUTPUT ${page_dir}/viewer.js ${page_dir}/index.html
  COMMAND ${CMAKE_COMMAND} -E make_directory ${page_dir}
  COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=${npm_dir}/node_modules ${npm_dir}/node_modules/.bin/esbuild
          ${CMAKE_CURRENT_SOURCE_DIR}/src/main.js --bundle --minify --format=iife --target=es2020
          --outfile=${page_dir}/viewer.js --log-level=warning
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/index.html ${page_dir}/index.html
  DEPENDS ${sources} ${CMAKE_CURRENT_SOURCE_DIR}/index.html ${npm_dir}/node_modules/.package-lock.json
  COMMENT "esbuild: the viewer's bundle (web/src -> viewer.js)"
  VERBATIM)
add_custom_target(nephele_viewer_page ALL DEPENDS ${page_dir}/viewer.js ${page_dir}/index.html)
add_dependencies(nephele nephele_viewer_page)  # `nephele view` copies the page
