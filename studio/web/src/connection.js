// The WebSocket to glint studio (protocol: studio/protocol.h): JSON text both ways, binary pictures
// from the server (uint32 LE header length, JSON header, JPEG). Requests carry an id and resolve
// with the server's "ok" or reject with its "error".

export function parsePicture(buffer) {
  const view = new DataView(buffer);
  const n = view.getUint32(0, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 4, n)));
  const jpeg = new Blob([new Uint8Array(buffer, 4 + n)], { type: 'image/jpeg' });
  return { header, jpeg };
}

export class Connection {
  constructor(url, handlers) {
    this.url = url;
    this.handlers = handlers;  // { message(json), picture({header, jpeg}), open(), close() }
    this.pending = new Map();
    this.nextId = 1;
    this.open();
  }

  open() {
    const ws = new WebSocket(this.url);
    ws.binaryType = 'arraybuffer';
    ws.onopen = () => this.handlers.open?.();
    ws.onclose = () => {
      this.handlers.close?.();
      for (const { reject } of this.pending.values()) reject(new Error('connection closed'));
      this.pending.clear();
      setTimeout(() => this.open(), 1000);  // the server restarted, or the network came back
    };
    ws.onmessage = (event) => {
      if (typeof event.data !== 'string') {
        this.handlers.picture?.(parsePicture(event.data));
        return;
      }
      const m = JSON.parse(event.data);
      if ((m.type === 'ok' || m.type === 'error') && this.pending.has(m.id)) {
        const { resolve, reject } = this.pending.get(m.id);
        this.pending.delete(m.id);
        if (m.type === 'ok') resolve(m); else reject(new Error(m.message));
      }
      this.handlers.message?.(m);
    };
    this.ws = ws;
  }

  // Sends a request; resolves with the "ok" answer, rejects with the server's error message.
  request(body) {
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      if (!this.ws || this.ws.readyState !== WebSocket.OPEN) {
        reject(new Error('not connected'));
        return;
      }
      this.pending.set(id, { resolve, reject });
      this.ws.send(JSON.stringify({ ...body, id }));
    });
  }

  // Sends raw text (tests of the server's validation).
  sendRaw(text) { this.ws.send(text); }
}
