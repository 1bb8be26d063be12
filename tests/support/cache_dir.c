#include "support/cache_dir.h"

#include <dirent.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

void cache_dir_clear(const char *dir, const char *suffix)
{
    DIR *d = opendir(dir);
    const size_t k = strlen(suffix);
    for (struct dirent *e; d && (e = readdir(d));) {
        size_t n = strlen(e->d_name);
        if (n < k || strcmp(e->d_name + n - k, suffix)) continue;
        char p[1024];
        snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
        unlink(p);
    }
    if (d) closedir(d);
}
