/* A decode-only reference for scripts/bench-vs-decode.sh: reads a Radiance .hdr
 * (new-style RLE or flat scanlines, -Y H +X W only) into a float RGB buffer on one
 * thread, the work any converter must do before it can start, and prints a checksum
 * so that the decode cannot be optimised away. Written for probecut from the format
 * description in Radiance's color.c; build with `gcc -O2 -o rgbe_decode rgbe_decode.c -lm`. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static unsigned char *read_file(const char *path, long *len) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    *len = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc(*len);
    if (!b || fread(b, 1, *len, f) != (size_t)*len) { fclose(f); return NULL; }
    fclose(f);
    return b;
}

/* One new-style RLE channel of `w` values into every 4th byte of `out`. */
static long rle_channel(const unsigned char *b, long pos, long len, unsigned char *out, int w) {
    int x = 0;
    while (x < w) {
        if (pos >= len) return -1;
        int count = b[pos++];
        if (count > 128) {
            count -= 128;
            if (x + count > w || pos >= len) return -1;
            unsigned char v = b[pos++];
            for (int i = 0; i < count; i++) out[4 * (x + i)] = v;
        } else {
            if (x + count > w || pos + count > len) return -1;
            for (int i = 0; i < count; i++) out[4 * (x + i)] = b[pos + i];
            pos += count;
        }
        x += count;
    }
    return pos;
}

int main(int argc, char **argv) {
    if (argc != 2) { fprintf(stderr, "usage: %s FILE.hdr\n", argv[0]); return 2; }
    long len;
    unsigned char *b = read_file(argv[1], &len);
    if (!b) { fprintf(stderr, "%s: cannot read\n", argv[1]); return 1; }
    /* Header: lines up to a blank one, then "-Y H +X W". */
    long pos = 0;
    while (pos < len) {
        long start = pos;
        while (pos < len && b[pos] != '\n') pos++;
        pos++;
        if (pos - start == 1) break;
    }
    int w, h;
    if (pos >= len || sscanf((const char *)b + pos, "-Y %d +X %d", &h, &w) != 2 || w <= 0 || h <= 0) {
        fprintf(stderr, "%s: unsupported resolution line\n", argv[1]);
        return 1;
    }
    while (pos < len && b[pos] != '\n') pos++;
    pos++;
    float *image = malloc(sizeof(float) * 3 * (size_t)w * h);
    unsigned char *line = malloc(4 * (size_t)w);
    float exponent[256];
    for (int e = 0; e < 256; e++) exponent[e] = e ? ldexpf(1.0f, e - 136) : 0.0f;
    for (int y = 0; y < h; y++) {
        if (w >= 8 && w < 32768 && pos + 4 <= len && b[pos] == 2 && b[pos + 1] == 2 && b[pos + 2] < 128) {
            pos += 4;
            for (int c = 0; c < 4 && pos >= 0; c++) pos = rle_channel(b, pos, len, line + c, w);
            if (pos < 0) { fprintf(stderr, "%s: bad scanline %d\n", argv[1], y); return 1; }
        } else {
            if (pos + 4L * w > len) { fprintf(stderr, "%s: truncated\n", argv[1]); return 1; }
            memcpy(line, b + pos, 4 * (size_t)w); /* flat (old-style runs not handled) */
            pos += 4L * w;
        }
        float *row = image + 3 * (size_t)y * w;
        for (int x = 0; x < w; x++) {
            float k = exponent[line[4 * x + 3]];
            row[3 * x] = k * line[4 * x];
            row[3 * x + 1] = k * line[4 * x + 1];
            row[3 * x + 2] = k * line[4 * x + 2];
        }
    }
    double sum = 0;
    /* A sparse sum: enough that the decode must happen, cheap enough not to be timed. */
    for (size_t i = 0; i < 3 * (size_t)w * h; i += 4099) sum += image[i];
    printf("%dx%d checksum %.6g\n", w, h, sum);
    free(image);
    free(line);
    free(b);
    return 0;
}
