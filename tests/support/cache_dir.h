// A test bed: empties a cache folder of one kind of cache file, so that a test's first bake, fit or compression is
// a fresh one (the cache tests of the PC/SG/ZH rows and of CPCA).
#pragma once

// Removes every file in dir whose name ends in suffix (e.g. ".prtb"); a missing folder is nothing to remove.
void cache_dir_clear(const char *dir, const char *suffix);
