# Builds the glints C/C++ examples against the shared and the static library, and under
# AddressSanitizer. The Rust tests (tests/capi_examples.rs) drive this; by hand:
#
#   cargo build --release
#   make -C c_examples GLINTS_LIB_DIR=$PWD/target/release OUT=/tmp/glints-examples
#   /tmp/glints-examples/ndf_query
#   /tmp/glints-examples/render_scene /tmp/scene.pfm
#   /tmp/glints-examples/path_tracer /tmp/path.pfm
#   ASAN_OPTIONS=detect_leaks=1 /tmp/glints-examples/hostile_asan
#
# Variables:
#   GLINTS_LIB_DIR      directory with libglints.so and libglints.a (default ../target/release)
#   GLINTS_INCLUDE_DIR  directory with glints.h (default ../include)
#   OUT                 build directory (default ./build)
#   EMBREE_LIB          embree3 or embree4 (default: embree4 if its header exists, as build.rs)
#   PREFIX              for `make install` (runs scripts/install.sh)

HERE := $(dir $(abspath $(lastword $(MAKEFILE_LIST))))
GLINTS_LIB_DIR ?= $(HERE)../target/release
GLINTS_INCLUDE_DIR ?= $(HERE)../include
OUT ?= $(HERE)build
EMBREE_LIB ?= $(if $(wildcard /usr/include/embree4/rtcore.h),embree4,embree3)

CC ?= cc
CXX ?= c++
CFLAGS ?= -O2 -g -Wall -Wextra -Werror
CXXFLAGS ?= -O2 -g -Wall -Wextra -Werror
CPPFLAGS += -I$(GLINTS_INCLUDE_DIR)

# What libglints.a needs besides itself (the Rust runtime, Embree; OpenImageIO is loaded at
# run time, on the first image read or written).
GLINTS_STATIC_LIBS := -l$(EMBREE_LIB) -lgcc_s \
	-lutil -lrt -lpthread -lm -ldl -lc
SHARED_LINK := -L$(GLINTS_LIB_DIR) -lglints -Wl,-rpath,$(GLINTS_LIB_DIR) -lpthread -lm
STATIC_LINK := $(GLINTS_LIB_DIR)/libglints.a $(GLINTS_STATIC_LIBS)
ASAN := -fsanitize=address -fno-omit-frame-pointer
# The hostile host also traps undefined behaviour on its side of the calls.
ASAN_UBSAN := -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer

C_EXAMPLES := ndf_query threads render_scene path_tracer
SHARED := $(addprefix $(OUT)/,$(C_EXAMPLES) cpp_include)
STATIC := $(addprefix $(OUT)/,$(addsuffix _static,$(C_EXAMPLES)))
ASANS := $(addprefix $(OUT)/,$(addsuffix _asan,$(C_EXAMPLES))) $(OUT)/hostile_asan

.PHONY: all shared static asan clean install
all: shared static asan
shared: $(SHARED)
static: $(STATIC)
asan: $(ASANS)

$(OUT):
	mkdir -p $@

$(OUT)/%: $(HERE)%.c $(HERE)common.h $(GLINTS_INCLUDE_DIR)/glints.h | $(OUT)
	$(CC) $(CPPFLAGS) -std=c11 $(CFLAGS) $< -o $@ $(SHARED_LINK)

$(OUT)/%_static: $(HERE)%.c $(HERE)common.h $(GLINTS_INCLUDE_DIR)/glints.h | $(OUT)
	$(CC) $(CPPFLAGS) -std=c11 $(CFLAGS) $< -o $@ $(STATIC_LINK)

$(OUT)/%_asan: $(HERE)%.c $(HERE)common.h $(GLINTS_INCLUDE_DIR)/glints.h | $(OUT)
	$(CC) $(CPPFLAGS) -std=c11 $(CFLAGS) $(ASAN) $< -o $@ $(SHARED_LINK)

$(OUT)/hostile_asan: $(HERE)hostile.c $(HERE)common.h $(GLINTS_INCLUDE_DIR)/glints.h | $(OUT)
	$(CC) $(CPPFLAGS) -std=c11 $(CFLAGS) $(ASAN_UBSAN) $< -o $@ $(SHARED_LINK)

$(OUT)/cpp_include: $(HERE)cpp_include.cpp $(GLINTS_INCLUDE_DIR)/glints.h | $(OUT)
	$(CXX) $(CPPFLAGS) -std=c++17 $(CXXFLAGS) $< -o $@ $(SHARED_LINK)

clean:
	rm -rf $(OUT)

install:
	$(HERE)../scripts/install.sh --prefix "$(PREFIX)" --lib-dir "$(GLINTS_LIB_DIR)"
