// Preloaded into every test under AddressSanitizer (tests/CMakeLists.txt): dlclose does nothing, so the Vulkan
// driver and the validation layer stay mapped until the process exits. LeakSanitizer then attributes their own leaks
// to their libraries (tests/lsan.supp suppresses those by name); once unloaded, the same leaks would show with
// addresses in whatever was mapped there later and could be neither attributed nor suppressed. Our own code never
// unloads anything, so nothing of ours is hidden by this.
int dlclose(void *handle);
int dlclose(void *handle)
{
    (void)handle;
    return 0;
}
