// Glint Studio's page: connects to the WebSocket of `glint studio`, shows a tile per camera, the
// pipeline's figures, the 3D view, and with a recording a scrubber over its frames. The state hook
// window.__glintStudio exposes what the page holds (tests read it).
import './style.css';
import { Connection } from './connection.js';
import { Tiles, FullView } from './tiles.js';
import { Scene3D } from './scene3d.js';
import { Setup } from './setup.js';
import { makeVolumeLayer, makeWandLayer } from './volume_layer.js';
import { Wizard } from './wizard.js';

const $ = (id) => document.getElementById(id);
const token = new URLSearchParams(location.search).get('token');
const wsUrl = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws${token ? `?token=${encodeURIComponent(token)}` : ''}`;

const state = {
  connected: false,
  hello: null,
  status: null,
  markers: null,          // the last live markers message
  review: null,           // the last review message
  pictures: {},           // camera name -> header of the last picture shown (live or review)
  picturesReceived: 0,
  errors: [],
  reviewing: false,
  masks: {},              // camera name -> pixels masked (the last mask message)
  streams: [],            // the streams being sent (url, frames_sent, send_errors, clients)
  volume: null,           // the map of the volume's summary (volume_layer.js), shown: state.volumeShown
  volumeShown: false,
  wandSamples: null,      // the calibration's wand samples' summary (volume_layer.js), shown: state.wandShown
  wandShown: false,
  wizard: null,           // the last wizard message (calibration: coverage, progress, result)
  wizardRig: null,        // the calibrated cameras shown in the 3D view (null: the rig's)
  wizardProgress: [],     // every calibration progress step seen ("stage done/total")
  watch: [],              // the live camera monitor's state per camera (status "watch" and "watch" messages)
  refinedRig: null,       // the answer to the last save_refined_rig (file, cameras)
};
let volumeLayer = null;
let volumeMessage = null, wandMessage = null, wandLayer = null;
let watchMessageAt = -1e9;  // performance.now() of the last "watch" message
let tiles = null;
const scene = new Scene3D($('view3d'));
const full = new FullView($('full'), () => conn.request({ type: 'view', camera: null }).catch(() => {}));

function say(text) {
  const m = $('messages');
  m.textContent = `${new Date().toLocaleTimeString()} ${text}\n${m.textContent}`.slice(0, 4000);
}

function onHello(h) {
  state.hello = h;
  setup.show(h.mode === 'setup');
  $('mode').textContent = h.mode === 'recording' ? `recording ${h.recording}` : h.mode === 'setup' ? `setup: making ${h.rig}` : `live ${h.rig}`;
  tiles = new Tiles($('tiles'), h.cameras, {
    setThreshold: async (camera, value) => {
      const r = await conn.request({ type: 'set_threshold', camera, value });
      say(r.message);
      if (state.reviewing) requestReview();  // the reviewed frame's blobs at the new threshold
      return r;
    },
    setControl: async (camera, control, value) => {
      const r = await conn.request({ type: 'set_control', camera, control, value });
      say(r.message);
      return r;
    },
    mask: async (camera, action) => {
      const r = await conn.request({ type: 'mask', camera, action });
      say(r.message);
      return r;
    },
    saveRefinedRig: async () => {
      const r = await conn.request({ type: 'save_refined_rig' });
      state.refinedRig = r.data;
      say(r.message);
      return r;
    },
    view: (name) => {
      const cam = h.cameras.find((c) => c.name === name);
      full.open(cam);
      conn.request({ type: 'view', camera: name }).catch((e) => say(e.message));
      if (state.reviewing) requestReview();
    },
  });
  scene.setCameras(h.cameras);
  state.wizardRig = null;
  $('wizard').hidden = h.mode === 'setup';
  $('review').hidden = !(h.review_frames > 0);
  $('record').hidden = !h.record_root;
  $('wizard-board-record').hidden = !h.record_root;
  $('review-frame').max = Math.max(0, h.review_frames - 1);
}

function onStatus(s) {
  state.status = s;
  tiles?.status(s.cameras);
  // A status is of a snapshot up to a second old: it does not undo a "watch" message just received.
  if (performance.now() - watchMessageAt > 1500) onWatch(s.watch);
  const rows = ['grouping', 'reconstruction', 'fill', 'end_to_end'].map((k) => {
    const l = s.latency[k];
    return `<tr><td>${k.replace(/_/g, ' ')}</td><td>${l.median_ms.toFixed(2)}</td><td>${l.p99_ms.toFixed(2)}</td><td>${l.count}</td></tr>`;
  });
  const det = s.cameras.map((c) => `<tr><td>detection ${c.name}</td><td>${c.detection.median_ms.toFixed(2)}</td><td>${c.detection.p99_ms.toFixed(2)}</td><td>${c.detection.count}</td></tr>`);
  $('latency').querySelector('tbody').innerHTML = det.concat(rows).join('');
  const camDrops = s.cameras.reduce((a, c) => a + c.drops, 0);
  $('drops').textContent = `drops: ${camDrops} camera frames, ${s.sets_dropped} sets; ${s.frames_output} frames output; pictures ${s.pictures.encoded} encoded (${s.pictures.encode_ms} ms each)`;
  $('clients').textContent = 'viewers: ' + s.clients.map((c) => `#${c.id} sent ${c.sent}, dropped ${c.dropped}, queued ${c.queued}`).join('; ');
  $('summary').textContent = `${s.elapsed.toFixed(1)} s  ${s.markers} markers (${s.predicted} predicted)  e2e ${s.latency.end_to_end_recent.median_ms.toFixed(2)} / ${s.latency.end_to_end_recent.p99_ms.toFixed(2)} ms`;
  if (s.review) $('review-state').textContent = `reconstruction ${s.review}`;
  $('record').textContent = s.recording ? '\u25A0 stop recording' : '\u25CF record';
  $('record').classList.toggle('recording', s.recording);
  $('wizard-board-record').textContent = s.recording ? '\u25A0 stop the board take' : '\u25CF record board take';
  $('wizard-board-record').classList.toggle('recording', s.recording);
}

function onWatch(entries) {
  if (!entries) return;
  state.watch = entries;
  tiles?.watch(entries);
}

function onPicture({ header, jpeg }) {
  if (header.review !== state.reviewing) return;  // a live picture while reviewing, or the reverse
  state.pictures[header.name] = { frame: header.frame, blobs: header.blobs.length, review: header.review, scale: header.scale, width: header.width, height: header.height, flagged: header.blobs.filter((b) => b[3] & ~8).length };
  state.picturesReceived++;
  tiles?.picture(header, jpeg);
  full.picture(header, jpeg);
}

const conn = new Connection(wsUrl, {
  open: () => { state.connected = true; $('connection').textContent = 'connected'; $('connection').className = 'good'; },
  close: () => { state.connected = false; $('connection').textContent = 'disconnected (retrying)'; $('connection').className = 'bad'; },
  picture: onPicture,
  message: (m) => {
    switch (m.type) {
      case 'hello': onHello(m); break;
      case 'status': onStatus(m); break;
      case 'markers':
        state.markers = m;
        if (!state.reviewing) {
          scene.update(m.markers, m.bodies);
          $('marker-count').textContent = `${m.markers.length} markers, frame ${m.frame}`;
        }
        break;
      case 'review':
        state.review = m;
        if (state.reviewing) {
          scene.update(m.markers);
          $('marker-count').textContent = `${m.markers.length} markers, recording frame ${m.recording_frame}`;
        }
        break;
      case 'error': state.errors.push(m.message); say(`error: ${m.message}`); break;
      case 'streams':
        state.streams = m.streams;
        $('streams').textContent = m.streams.length === 0 ? 'streams: none (glint studio --stream URL)'
          : 'streams: ' + m.streams.map((s) => `${s.url} ${s.frames_sent} frames sent, ${s.send_errors} send errors${s.clients ? `, ${s.clients} clients` : ''}`).join('; ');
        break;
      case 'mask': state.masks[m.camera] = m.masked; tiles?.mask(m.camera, m.masked); break;
      case 'message': say(m.text); break;
      case 'volume': onVolume(m); break;
      case 'wand_samples': wandMessage = m; onWandSamples(); break;
      case 'watch': watchMessageAt = performance.now(); onWatch(m.cameras); break;
      case 'wizard':
        state.wizard = m;
        if (m.phase === 'calibrating' || m.phase === 'board') state.wizardProgress.push(`${m.progress.stage} ${m.progress.done}/${m.progress.total}`);
        wizard.update(m);
        break;
      default: break;
    }
  },
});

function onVolume(v) {
  volumeMessage = v;
  if (wandMessage) onWandSamples();  // its cells without samples
  if (volumeLayer) scene.scene.remove(volumeLayer.object);
  volumeLayer = makeVolumeLayer(v);
  volumeLayer.object.visible = state.volumeShown;
  scene.scene.add(volumeLayer.object);
  state.volume = volumeLayer.summary;
  const s = volumeLayer.summary;
  $('volume-label').textContent = s.triangulable
    ? `volume map: ${s.triangulable} of ${s.points} points seen by 2+ cameras, green ${s.best_mm.toFixed(2)} to red ${s.worst_mm.toFixed(2)} mm`
    : 'volume map: no point is seen by 2 cameras';
}
function showVolume(on) {
  state.volumeShown = on;
  if (volumeLayer) volumeLayer.object.visible = on;
}
$('volume-on').addEventListener('change', (e) => showVolume(e.target.checked));

// Where the calibration's wand was seen: points in the volume, and the map's cells it missed.
function onWandSamples() {
  if (wandLayer) scene.scene.remove(wandLayer.object);
  wandLayer = makeWandLayer(wandMessage, volumeMessage);
  wandLayer.object.visible = state.wandShown;
  scene.scene.add(wandLayer.object);
  const s = wandLayer.summary;
  state.wandSamples = s;
  $('wand-label').textContent = `${s.count} wand samples from ${s.file}` +
    (s.cells !== null ? `; ${s.cells_without} of ${s.cells} cells seen by 2+ cameras have none (wave there)` : '');
}
function showWand(on) {
  state.wandShown = on;
  if (wandLayer) wandLayer.object.visible = on;
}
$('wand-on').addEventListener('change', (e) => showWand(e.target.checked));

const toggleRecording = () => {
  conn.request({ type: 'record', on: !state.status?.recording }).then((r) => say(r.message), (e) => say(e.message));
};
$('wizard-board-record').addEventListener('click', toggleRecording);  // a board take is a take
$('record').addEventListener('click', () => {
  toggleRecording();
});

// Review: scrubbing sends the frame wanted; the server answers with every camera's picture of it.
let reviewTimer = null;
function requestReview() {
  clearTimeout(reviewTimer);
  reviewTimer = setTimeout(() => {
    const frame = Number($('review-frame').value);
    $('review-label').textContent = `frame ${frame}`;
    conn.request({ type: 'review_frame', frame }).catch((e) => say(e.message));
  }, 30);
}
$('review-on').addEventListener('change', (e) => {
  state.reviewing = e.target.checked;
  scene.clearTrails();
  if (state.reviewing) requestReview();
});
$('review-frame').addEventListener('input', () => { scene.clearTrails(); requestReview(); });
for (const [id, step] of [['review-prev', -1], ['review-next', 1]]) {
  $(id).addEventListener('click', () => {
    const r = $('review-frame');
    r.value = Math.min(Number(r.max), Math.max(0, Number(r.value) + step));
    scene.clearTrails();
    requestReview();
  });
}

const setup = new Setup($('setup'), (body) => conn.request(body), say);
// The calibrated cameras replace the rig's frusta (in green) until the studio starts again on the
// saved rig.
const wizard = new Wizard($('wizard'), (body) => conn.request(body), say, (cams) => {
  state.wizardRig = cams;
  scene.setCameras(cams, 0x35e06b);
});

window.__glintStudio = {
  setup: { add: (cam) => { setup.add(cam); }, scan: () => setup.scan(), write: () => setup.write(), chosen: () => setup.chosen() },
  state,
  scene: { markers: () => scene.snapshot(), error: () => scene.error ?? null, framing: () => scene.framing() },
  request: (body) => conn.request(body),
  sendRaw: (text) => conn.sendRaw(text),
  setReviewing: (on) => { $('review-on').checked = on; $('review-on').dispatchEvent(new Event('change')); },
  setReviewFrame: (k) => { $('review-frame').value = k; requestReview(); },
  showVolume: (on) => { $('volume-on').checked = on; showVolume(on); },
  showWand: (on) => { $('wand-on').checked = on; showWand(on); },
};
