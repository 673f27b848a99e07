// edmd live view, the page served by `edmd view`: a websocket to the server, drawing by
// ViewerUI. Binary messages are frames; text messages are JSON (hello, status, stats). After
// drawing a frame the page sends {"type": "ack"}, which lets the server send the next one.
import {ViewerUI} from "./draw.js";

const ui = new ViewerUI(document.getElementById("view"), (msg) => send(msg));
const url = new URL("ws", location.href);
url.protocol = location.protocol === "https:" ? "wss:" : "ws:";
const ws = new WebSocket(url.href);
ws.binaryType = "arraybuffer";

function send(msg) {
  if (ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(msg));
}

ws.onmessage = (event) => {
  if (typeof event.data === "string") {
    const msg = JSON.parse(event.data);
    if (msg.type === "hello") ui.onHello(msg);
    else if (msg.type === "status") ui.onStatus(msg);
    else if (msg.type === "stats") ui.onStats(msg);
    return;
  }
  ui.onFrame(event.data);
  send({type: "ack"});
};
ws.onclose = () => {
  document.title = "edmd view (disconnected)";
  ui.el.message.textContent = "the simulation has stopped (the server closed the connection)";
};

// for tests and the browser console
window.edmdView = ui;
