// Linked with one lib/ area whole and only the areas it may use (lib/meson.build): a call into
// any other area leaves an undefined symbol, so the link, and with it the build, fails.
int main() { return 0; }
