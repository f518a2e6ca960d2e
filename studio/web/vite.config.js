// Vite builds the single-page app into the CMake build folder (--outDir from studio/CMakeLists.txt).
import { defineConfig } from 'vite';

export default defineConfig({
  base: './',
  build: { target: 'es2020', sourcemap: false, chunkSizeWarningLimit: 1024 },
});
