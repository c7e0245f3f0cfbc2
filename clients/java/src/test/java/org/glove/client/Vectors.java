package org.glove.client;

import com.google.gson.JsonObject;
import com.google.gson.JsonParser;
import java.io.IOException;
import java.io.UncheckedIOException;
import java.nio.charset.StandardCharsets;
import java.nio.file.Files;
import java.nio.file.Path;
import java.nio.file.Paths;

/** docs/protocol/vectors.json and the repository root, for the tests. */
final class Vectors {
    private static JsonObject cache;

    private Vectors() {
    }

    static Path root() {
        String r = System.getProperty("glove.root");
        return (r != null ? Paths.get(r) : Paths.get("../..")).toAbsolutePath().normalize();
    }

    static synchronized JsonObject load() {
        if (cache == null) {
            try {
                String text = Files.readString(root().resolve("docs/protocol/vectors.json"), StandardCharsets.UTF_8);
                cache = JsonParser.parseString(text).getAsJsonObject();
            } catch (IOException e) {
                throw new UncheckedIOException(e);
            }
        }
        return cache;
    }

    static byte[] hex(String s) {
        byte[] b = new byte[s.length() / 2];
        for (int i = 0; i < b.length; i++) {
            b[i] = (byte) Integer.parseInt(s.substring(2 * i, 2 * i + 2), 16);
        }
        return b;
    }
}
