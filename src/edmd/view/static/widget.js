// edmd live view, the Jupyter widget (anywidget): glue between the widget's model and
// ViewerUI (draw.js, which the Python side puts in front of this file as one module).
// Traits: "hello", "status", "stats" (JSON), "frame" (bytes, a DataView here). Controls go to
// Python as custom messages; {"type": "ack"} after each frame asks for the next one.
export default {
  render({model, el}) {
    const ui = new ViewerUI(el, (msg) => model.send(msg));
    const hello = model.get("hello");
    if (hello && hello.palettes) ui.onHello(hello);
    const drawFrame = () => {
      const data = model.get("frame");
      if (!ui.palettes || !data || data.byteLength === 0) return;
      ui.onFrame(data);
      model.send({type: "ack"});
    };
    model.on("change:hello", () => ui.onHello(model.get("hello")));
    model.on("change:status", () => ui.onStatus(model.get("status")));
    model.on("change:stats", () => ui.onStats(model.get("stats")));
    model.on("change:frame", drawFrame);
    if (model.get("stats") && model.get("stats").history) ui.onStats(model.get("stats"));
    drawFrame();
    // the widget's stop button means: stop playing (the kernel and the simulation stay)
    ui.el.stop.style.display = "none";
  },
};
