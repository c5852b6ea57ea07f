// session.js in Node, for tests/web/test_teleop.py: reads one JSON request on stdin and
// prints the answer.
//
//   {"measures": {"env", "measures", "episodes": [{"pusher", "block", "steps"}]}}
//       -> each episode's episodeMeasures
//   {"stored": {"config": ..., "texts": [TEXT or null, ...]}}
//       -> readStored of each text
//   {"file": {"config": ..., "session": ...}} -> sessionFile
import { episodeMeasures, readStored, sessionFile } from "../src/session.js";

const chunks = [];
for await (const chunk of process.stdin) chunks.push(chunk);
const request = JSON.parse(Buffer.concat(chunks).toString("utf8"));
const answer = {};
if (request.measures) {
  const { env, measures, episodes } = request.measures;
  answer.measures = episodes.map((e) => {
    try {
      return episodeMeasures(e.pusher, e.block, e.steps, env, measures);
    } catch (error) {
      return { error: error.message };
    }
  });
}
if (request.stored) {
  answer.stored = request.stored.texts.map((text) => readStored(text, request.stored.config));
}
if (request.file) answer.file = sessionFile(request.file.session, request.file.config);
console.log(JSON.stringify(answer));
