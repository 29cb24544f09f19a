# Inlines web/viewer.css and the web/*.js scripts into web/index.html and writes it as one C++
# string: kPageHtml.
file(READ ${WEB_DIR}/index.html html)
file(READ ${WEB_DIR}/viewer.css css)
# The scripts in dependency order; each adds to the one global object W.
set(js "")
foreach(part camera frames slices tf_editor main)
  file(READ ${WEB_DIR}/${part}.js text)
  string(APPEND js "// ---- ${part}.js\n${text}\n")
endforeach()
string(REPLACE "/*@STYLE@*/" "${css}" html "${html}")
string(REPLACE "/*@SCRIPT@*/" "${js}" html "${html}")
string(FIND "${html}" ")wvol_page\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "the page contains the raw-string delimiter )wvol_page\"")
endif()
file(WRITE ${OUT}.tmp "// Generated from viewer/web by viewer/embed_page.cmake; do not edit.\nnamespace wvol::viewer {\nextern const char kPageHtml[];\nconst char kPageHtml[] = R\"wvol_page(${html})wvol_page\";\n}  // namespace wvol::viewer\n")
file(RENAME ${OUT}.tmp ${OUT})
